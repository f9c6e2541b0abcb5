name: Base world base_brick - skimage brick (a wall of verticals, no door) and immunohistochemistry (no red); Killian 2133-2138 (straight)
description: >
  A healthy world of the campaign fault models (knowledge/hallway_door/worlds/make_worlds.py):
  three frames per camera, oldest first, six sonar-ring scans; no belief is entered.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [data/base_brick_bw_camera_0.jpg, data/base_brick_bw_camera_1.jpg, data/base_brick_bw_camera_2.jpg]
    color_camera: [data/base_brick_color_camera_0.jpg, data/base_brick_color_camera_1.jpg, data/base_brick_color_camera_2.jpg]
  ranges: {ultrasonics: data/base_brick_ring.csv}
expect:
  status: planner_alerted
  causes: [{type: errant_expectation}]
