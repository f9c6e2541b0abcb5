name: From data, four transducers go silent where the ring heard near walls - a dead arc
description: >
  Transducers 5-8 read the maximum range in the newest scan (ultrasonics:dead_transducers)
  although each heard a wall within 3 m one scan before: a surface that near does not vanish
  between two scans.  The sonar diagnostic confirms a dead arc.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_2.jpg]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: data/faulted_ring_dead_arc.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: prune, removed: [ultrasonics]}
