name: From data, half of the b&w camera's readout dies - a dead region, not a light change
description: >
  The bottom half of the newest b&w frame is exactly 0 (camera:partial_blackout).  The frame's
  mean falls below 110, but the rest of the frame shows the sensor's live noise and the dead
  half none: the light challenge leaves the b&w camera inconclusive (its darkness is the
  camera's) and the diagnostic confirms a dead region.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, data/faulted_blackout_bw_2.png]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [bw_camera]}]
  recovery: {action: prune, removed: [bw_camera]}
