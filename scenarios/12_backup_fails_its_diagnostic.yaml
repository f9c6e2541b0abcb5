name: Dim lights; the infrared backup fails its own diagnostic, so the b&w camera is pruned instead
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.7, 0.0, 0.3]
  bw_camera: [0.0, 0.9, 0.1]
  color_camera: [0.6, 0.1, 0.3]
  ir_camera: [0.8, 0.0, 0.2]
world:
  images:
    bw_camera: data/door_dark_bw.png
    color_camera: data/door_dark_color.png
    ir_camera: data/door_blank_bw.png   # a dead infrared camera: constant frame
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: prune, removed: [bw_camera], added: []}
  fused: {support: 0.87}
