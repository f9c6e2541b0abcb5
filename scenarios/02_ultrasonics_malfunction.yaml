name: Ultrasonics malfunction, a transducer stuck across scans (section 4.3)
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.0, 1.0, 0.0]        # the stuck transducer hides the corner
  bw_camera: [1.0, 0.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring_stuck.csv}
  selftest: {ultrasonics: pass}
expect:
  status: recovered
  tests:
    - {name: "challenge:light_intensity", outcome: denied}
    - {name: "diagnostic:ultrasonics", outcome: confirmed}
    - {name: "diagnostic:bw_camera", outcome: denied}
    - {name: "diagnostic:color_camera", outcome: denied}
  causes: [{type: sensor_malfunction, sensors: [ultrasonics], precondition: null}]
  recovery: {action: prune, removed: [ultrasonics]}
  fused: {support: 1.0}
