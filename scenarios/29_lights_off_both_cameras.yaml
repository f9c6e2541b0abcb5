name: The hallway lights go out; one environmental change degrades both cameras at once, and both are pruned
description: >
  One cause, several sensors: with the lights switched off the scene has a tenth of its light
  (eight histogram compressions of the real photographs).  The b&w camera's mean falls to 13.0
  (threshold 110) and even the camcorder, its auto-gain at its maximum, reaches only 95.9
  (threshold 100), so both see against the door while the ring sees the corner.  Fusion fails
  with high conflict; the light-intensity challenge confirms the violation on both cameras
  (bitmask 0x6), which explains them both; the ring is not explained, so its diagnostic still
  runs and finds it working.  The one environmental change names both cameras and both are
  pruned: the infrared backup has no evidence at hand to replace the b&w camera.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.9, 0.0, 0.1]
  bw_camera: [0.0, 0.8, 0.2]
  color_camera: [0.0, 0.8, 0.2]
world:
  images: {bw_camera: data/door_night_bw.png, color_camera: data/door_night_color.png}
  ranges: {ultrasonics: data/ring_corner.csv}
expect:
  status: recovered
  failure: {step: fusion, errors: [{kind: high_conflict}]}
  tests:
    - {name: "challenge:light_intensity", outcome: confirmed, implicated: [bw_camera, color_camera],
       evidence: {bitmask: 6}}
    - {name: "diagnostic:ultrasonics", outcome: denied}
    - {name: "diagnostic:bw_camera", outcome: skipped}
    - {name: "diagnostic:color_camera", outcome: skipped}
  causes: [{type: environmental_change, precondition: light_intensity, sensors: [bw_camera, color_camera]}]
  recovery: {action: prune, removed: [bw_camera, color_camera], plan: door}
  fused: {support: 0.9}
