name: From data alone, a dead arc reported as NaN (REP 117) is missing data, not open space, and its diagnostic finds it
description: >
  Driving up to the end of a Killian corridor (scans 106-111), the right half of the sonar ring
  is dead and its driver says so as REP 117 does: NaN, an erroneous reading, written in the range
  file as empty cells.  Kept as NaN, the readings are missing: cornerness fits its walls to the
  left half alone and, with half the ring unknown, has no confidence (0, 0, 1), so the failure
  is missing data on the ring; the diagnostic sees the dropouts and the malfunction is
  confirmed, the ring pruned and the cameras fuse on.  Read as the 10 m maximum (as the replay
  once clamped NaN), the dead half is open space: cornerness finds "no corner" (0, 0.8, 0.2),
  conflicts with both cameras, every diagnostic denies, and the planner is alerted of an errant
  expectation.
knowledge: hallway_door
plan: door
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {ultrasonics: data/ring_corner_dead_right_nan.csv}
expect:
  status: recovered
  beliefs:
    ultrasonics: {source: extracted, belief: [0.0, 0.0, 1.0]}
  failure: {step: preprocessing, errors: [{kind: missing_data, sensors: [ultrasonics]}]}
  suspects: [ultrasonics]
  tests:
    - {name: "diagnostic:ultrasonics", outcome: confirmed}
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: prune, removed: [ultrasonics], plan: door}
  fused: {support: 0.99}
