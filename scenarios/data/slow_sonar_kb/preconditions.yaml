preconditions:
  - id: light_intensity
    attribute: mean pixel value of the camera image
    expected: {bw_camera: {min: 110}, color_camera: {min: 100}}
    challenge: camera:intensity_challenge
