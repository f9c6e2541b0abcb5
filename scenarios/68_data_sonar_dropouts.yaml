name: From data, two transducers miss pings - the driver reports 0, an invalid reading
description: >
  Transducers 8 and 9 read 0 (no measurement) now and then and in the newest scan
  (ultrasonics:dropouts); the extractor leaves them out, and the diagnostic confirms a
  malfunction: no valid reading where the ring must measure.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_2.jpg]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: data/faulted_ring_dropouts.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: prune, removed: [ultrasonics]}
