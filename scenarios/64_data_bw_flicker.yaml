name: From data, the b&w camera flickers - brightness up then down over its frames
description: >
  The last two b&w frames scaled by 1.4 and then 0.6 (camera:flicker): the newest is dark, but a
  light dims once; the light challenge leaves it inconclusive and the diagnostic finds the
  flicker over the three frames.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, data/faulted_flicker_bw_1.png, data/faulted_flicker_bw_2.png]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [bw_camera]}]
  recovery: {action: prune, removed: [bw_camera]}
