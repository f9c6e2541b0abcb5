name: Dim lights, the b&w camera conflicts with the others (section 4.2, Figures 5-6)
knowledge: hallway_door
plan: door
beliefs:                              # as typed into the paper's simulator (Figure 5a)
  ultrasonics: [1.0, 0.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_dark_color.png}
  ranges: {ultrasonics: data/ring.csv}
  selftest: {ultrasonics: pass}
expect:
  status: recovered
  failure: {step: fusion, errors: [{kind: high_conflict, sensors: [ultrasonics, bw_camera, color_camera]}]}
  suspects: [ultrasonics, bw_camera, color_camera]
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: prune, removed: [bw_camera], plan: door}
  fused: {support: 1.0, against: 0.0, dontknow: 0.0}
