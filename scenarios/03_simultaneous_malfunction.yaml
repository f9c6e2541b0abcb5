name: Simultaneous malfunction of the b&w camera and the ultrasonics (section 4.3)
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.0, 1.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_blank_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring_stuck.csv}
  selftest: {ultrasonics: pass}
expect:
  status: recovered
  tests:
    - {name: "challenge:light_intensity", outcome: inconclusive}   # a blank frame says nothing of the light
    - {name: "diagnostic:ultrasonics", outcome: confirmed}
    - {name: "diagnostic:bw_camera", outcome: confirmed}
    - {name: "diagnostic:color_camera", outcome: denied}
  causes:
    - {type: sensor_malfunction, sensors: [ultrasonics]}
    - {type: sensor_malfunction, sensors: [bw_camera]}
  recovery: {action: prune, removed: [ultrasonics, bw_camera]}
  fused: {support: 1.0}
