name: Base world base_cameraman - skimage camera (the tripod's verticals) and coffee (the red cup); Killian 858-863 (a corner)
description: >
  A healthy world of the campaign fault models (knowledge/hallway_door/worlds/make_worlds.py):
  three frames per camera, oldest first, six sonar-ring scans; no belief is entered.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [data/base_cameraman_bw_camera_0.jpg, data/base_cameraman_bw_camera_1.jpg, data/base_cameraman_bw_camera_2.jpg]
    color_camera: [data/base_cameraman_color_camera_0.jpg, data/base_cameraman_color_camera_1.jpg, data/base_cameraman_color_camera_2.jpg]
  ranges: {ultrasonics: data/base_cameraman_ring.csv}
expect:
  status: no_failure
