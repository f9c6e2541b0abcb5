name: Base world heldout_horse - skimage horse (silhouette verticals) and the right of coffee; Killian 2637-2642 (a corner)
description: >
  A healthy world of the campaign fault models (knowledge/hallway_door/worlds/make_worlds.py):
  three frames per camera, oldest first, six sonar-ring scans; no belief is entered.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [data/heldout_horse_bw_camera_0.jpg, data/heldout_horse_bw_camera_1.jpg, data/heldout_horse_bw_camera_2.jpg]
    color_camera: [data/heldout_horse_color_camera_0.jpg, data/heldout_horse_color_camera_1.jpg, data/heldout_horse_color_camera_2.jpg]
  ranges: {ultrasonics: data/heldout_horse_ring.csv}
expect:
  status: no_failure
