preconditions:
  - id: rain
    attribute: rain rate (mm/h)
    expected: {lidar: {max: 2.0}, camera: {max: 4.0}}
    challenge: rover:rain_challenge
    uses: [rain_gauge]             # the gauge is read actively to corroborate: its diagnostic runs first
  - id: satellite_visibility
    attribute: satellites in view
    expected: {gps: {min: 5}}
    challenge: rover:satellite_challenge
