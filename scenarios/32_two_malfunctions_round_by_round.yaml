name: From data alone, a blank b&w frame and a stuck transducer, found round by round
description: >
  The b&w camera's frame is blank (missing data) and a transducer stuck in the sonar ring hides
  the corner (the ring says no door).  Only the b&w camera is a suspect of the missing data, so
  the first round finds it alone; pruning it leaves the colour camera and the ultrasonics in
  conflict.  The paper prunes the b&w camera, fusion fails again and the next round (the paper's
  loop back to fusion) finds the ultrasonics.  Under sfxeh the same: a repair predicted to fail
  again is applied while handling rounds remain, and refused (the planner alerted) only on the
  last round.
knowledge: hallway_door
plan: door
world:
  images: {bw_camera: data/door_blank_bw.png, color_camera: data/hallway_color.png}
  ranges: {ultrasonics: data/ring_corner_stuck.csv}
expect:
  status: recovered
  beliefs:
    ultrasonics: {source: extracted, belief: [0.0, 0.8, 0.2]}
    bw_camera: {source: extracted, belief: [0.0, 0.0, 1.0]}
  rounds:
    - causes: [{type: sensor_malfunction, sensors: [bw_camera]}]
      recovery: {action: prune, removed: [bw_camera]}
      resumed: {failure: {step: fusion}}     # predicted, and applied: rounds remain
    - causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
      recovery: {action: prune, removed: [ultrasonics]}
  recovery: {action: prune, removed: [bw_camera, ultrasonics]}
  fused: {support: 0.9}
