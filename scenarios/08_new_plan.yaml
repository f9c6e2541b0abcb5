name: The only sensor of the plan fails; removal would empty it, so a new plan is recommended
knowledge: hallway_door
plan: door_sonar
beliefs:
  ultrasonics: [0.0, 0.0, 1.0]        # no echoes at all: missing data
  bw_camera: [0.8, 0.1, 0.1]          # evidence at hand for the plan selected next
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/door_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring_dead.csv}
  available: [ultrasonics, bw_camera, color_camera]   # the robot as configured (no split ring)
expect:
  status: replanned
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: new_plan, removed: [ultrasonics], added: [bw_camera, color_camera], plan: door_vision}
  fused: {support: 0.98}
