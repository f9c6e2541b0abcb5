name: From data, the colour camcorder's red channel fails - a colour cast, not a light change
description: >
  The newest colour frame's red channel at a fifth of its gain (camera:colour_cast): no red
  extinguisher, and the frame's mean falls below the camcorder's minimum.  The light challenge
  does not take that for the light (the channel balance moved; the b&w camera saw the light
  hold); the camera diagnostic finds the cast against the earlier frames.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_2.jpg]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, data/faulted_cast_color_2.png]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [color_camera]}]
  recovery: {action: prune, removed: [color_camera]}
