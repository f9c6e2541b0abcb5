name: Missing data from the color camera, whose frame is frozen
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.9, 0.0, 0.1]
  bw_camera: [0.8, 0.1, 0.1]
  color_camera: [0.0, 0.0, 1.0]       # dontknow 1.0: missing data
world:
  images:
    bw_camera: data/door_bw.png
    color_camera: [data/door_color.png, data/door_color.png]   # the same frame twice: frozen
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  failure: {step: preprocessing, errors: [{kind: missing_data, sensors: [color_camera]}]}
  suspects: [color_camera]
  tests:
    - {name: "challenge:light_intensity", sensors: [bw_camera, color_camera], outcome: denied}
    - {name: "diagnostic:color_camera", outcome: confirmed}
  causes: [{type: sensor_malfunction, sensors: [color_camera]}]
  recovery: {action: prune, removed: [color_camera]}
  fused: {support: 0.98}
