name: From data alone, lights on - every extractor sees the door and fusion succeeds
description: >
  No beliefs are typed in: each sensor's extractor computes its body of evidence's belief from the
  world data (strong vertical edges, a red region, a corner in the sonar ring).
knowledge: hallway_door
plan: door
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {ultrasonics: data/ring_corner.csv}
expect:
  status: no_failure
  beliefs:
    ultrasonics: {source: extracted, belief: [0.9, 0.0, 0.1]}
    bw_camera: {source: extracted, belief: [0.9, 0.0, 0.1]}
    color_camera: {source: extracted, belief: [0.9, 0.0, 0.1]}
  fused: {support: 1.0}
