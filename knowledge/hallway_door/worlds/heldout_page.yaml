name: Base world heldout_page - skimage page (text columns) and the right of astronaut; Killian 3798-3803 (a corner)
description: >
  A healthy world of the campaign fault models (knowledge/hallway_door/worlds/make_worlds.py):
  three frames per camera, oldest first, six sonar-ring scans; no belief is entered.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [data/heldout_page_bw_camera_0.jpg, data/heldout_page_bw_camera_1.jpg, data/heldout_page_bw_camera_2.jpg]
    color_camera: [data/heldout_page_color_camera_0.jpg, data/heldout_page_color_camera_1.jpg, data/heldout_page_color_camera_2.jpg]
  ranges: {ultrasonics: data/heldout_page_ring.csv}
expect:
  status: no_failure
