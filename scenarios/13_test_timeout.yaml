name: A sonar diagnostic that hangs is abandoned at its budget and recorded as timeout
description: >
  The ultrasonics diagnostic never answers; after its budget (0.6 s) it is recorded as timeout, an
  outcome that never confirms anything, and testing goes on.  The light challenge explains the b&w
  camera, which is pruned.
knowledge: data/slow_sonar_kb
plan: door
beliefs:
  ultrasonics: [1.0, 0.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_dark_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  tests:
    - {name: "challenge:light_intensity", outcome: confirmed}
    - {name: "diagnostic:ultrasonics", outcome: timeout}
    - {name: "diagnostic:bw_camera", outcome: skipped}
    - {name: "diagnostic:color_camera", outcome: denied}
  causes: [{type: environmental_change, sensors: [bw_camera]}]
  recovery: {action: prune, removed: [bw_camera]}
  fused: {support: 1.0}
