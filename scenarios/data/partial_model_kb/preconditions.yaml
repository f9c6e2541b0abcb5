# Environmental pre-conditions: what the environment must be for a sensor to perform acceptably.
preconditions:
  - id: light_intensity
    attribute: mean pixel value of the camera image
    expected:                       # the paper's thresholds (Figure 5b)
      bw_camera: {min: 110}
      color_camera: {min: 100}
    challenge: camera:intensity_challenge
  - id: ir_illumination
    attribute: mean pixel value of the near-infrared image
    # The illuminator lights the scene for the near-infrared camera: its frames are as bright as
    # the b&w camera's in full light (door_bw.png, mean 129) only while it works.
    expected:
      ir_camera: {min: 110}
    challenge: camera:intensity_challenge
