# Environmental pre-conditions: what the environment must be for a sensor to perform acceptably.
preconditions:
  - id: light_intensity
    attribute: mean pixel value of the camera image
    # Minimum mean pixel value per camera (section 4.2, Figure 5b: "thresholds bandw: 110 color: 100").
    expected:
      bw_camera: {min: 110}
      color_camera: {min: 100}
    challenge: camera:intensity_challenge
    uses: []            # reads the images that led to the failure; no other sensor is used actively
