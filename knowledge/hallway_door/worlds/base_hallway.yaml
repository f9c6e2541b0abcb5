name: Base world base_hallway - the rendered hallway door, lights on; Killian 106-111 (a corridor's end, corner ahead)
description: >
  A healthy world of the campaign fault models (knowledge/hallway_door/worlds/make_worlds.py):
  three frames per camera, oldest first, six sonar-ring scans; no belief is entered.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [data/base_hallway_bw_camera_0.jpg, data/base_hallway_bw_camera_1.jpg, data/base_hallway_bw_camera_2.jpg]
    color_camera: [data/base_hallway_color_camera_0.jpg, data/base_hallway_color_camera_1.jpg, data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: data/base_hallway_ring.csv}
expect:
  status: no_failure
