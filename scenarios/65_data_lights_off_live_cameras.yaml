name: From data, the lights go out - both cameras dark but live, an environmental change
description: >
  Twelve histogram compressions of the newest frames (0.75 ** 12 of the light), the camcorder's
  auto-gain topped out, and each sensor's read noise of 2 gray levels: both frames are nearly
  black, but a live sensor's noise says the cameras work.  The light challenge confirms the
  change (bitmask 0x6) and no camera is called dead; only the b&w body failed (high
  uncertainty), so the colour camera's violation is a finding passed to the planner, not a
  cause.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, data/faulted_night_bw_2.png]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, data/faulted_night_color_2.png]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: prune, removed: [bw_camera]}
