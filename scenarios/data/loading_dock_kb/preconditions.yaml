# The camera needs light over the bay; the plates need nothing of the environment.
preconditions:
  - id: light_intensity
    attribute: mean pixel value of the camera image
    expected:
      dock_camera: {min: 100}
    challenge: camera:intensity_challenge
