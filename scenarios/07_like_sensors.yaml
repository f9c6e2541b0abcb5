name: One sonar arc of a set of like sensors is stuck; only it is pruned
knowledge: hallway_door
plan: door_arcs
beliefs:
  sonar_left: [0.0, 1.0, 0.0]
  sonar_right: [1.0, 0.0, 0.0]
  bw_camera: [1.0, 0.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_bw.png, color_camera: data/door_color.png}
  ranges: {sonar_left: data/ring_left_stuck.csv, sonar_right: data/ring_right.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [sonar_left]}]
  recovery: {action: prune, removed: [sonar_left], plan: door_arcs}
  fused: {support: 1.0}
