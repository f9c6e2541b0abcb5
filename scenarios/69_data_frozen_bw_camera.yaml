name: From data, the b&w frame grabber freezes on an old view - frozen over its frames
description: >
  The b&w camera's last two frames are the same buffer, a view of gravel from before the
  robot turned to the door: no vertical lines, so the b&w body denies the door against the
  other two.  Real video never repeats a frame byte for byte; the diagnostic confirms a frozen
  camera.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_gravel_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_gravel_bw_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_gravel_bw_camera_1.jpg]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [bw_camera]}]
  recovery: {action: prune, removed: [bw_camera]}
