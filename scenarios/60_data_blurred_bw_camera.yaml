name: From data, the b&w camera's lens loses focus - its diagnostic finds the blur over its frames
description: >
  The newest b&w frame is blurred (camera:blur, 4 px) after two sharp ones: the door frame's
  vertical lines fade, the b&w body denies the door against the other two.  A blur is no
  light change (the mean holds); the camera diagnostic compares the frame's sharpness with the
  earlier frames' and confirms a malfunction.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, data/faulted_blurred_bw_2.png]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [bw_camera]}]
  recovery: {action: prune, removed: [bw_camera]}
