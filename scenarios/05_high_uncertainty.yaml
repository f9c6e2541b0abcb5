name: High uncertainty from the b&w camera in dim light
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.9, 0.0, 0.1]
  bw_camera: [0.1, 0.1, 0.8]          # 0.7 <= dontknow < 1.0: high uncertainty
  color_camera: [0.8, 0.1, 0.1]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_dark_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  failure: {step: preprocessing, errors: [{kind: high_uncertainty, sensors: [bw_camera]}]}
  suspects: [bw_camera]
  tests:
    - {name: "challenge:light_intensity", outcome: confirmed}
    - {name: "diagnostic:bw_camera", outcome: skipped}     # explained: testing stops early
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: prune, removed: [bw_camera]}
