name: The ring delivers no scans and its on-board self-test reports a failure; that alone confirms the malfunction
description: >
  The ultrasonic ring's firmware runs a self-test of its transducer drive and reports the result
  beside the readings (world.selftest).  Here the ring sends no scan at all (missing data) and
  its self-test reports "fail".  Without range data the sonar diagnostic could say nothing (an
  absent scan is not evidence of a malfunction); the failed self-test is evidence on its own, so
  the diagnostic confirms the malfunction and the ring is pruned.  The laser backup has no
  evidence at hand, so it cannot replace the ring.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.0, 0.0, 1.0]        # no scans: missing data
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  selftest: {ultrasonics: fail}
expect:
  status: recovered
  beliefs:
    bw_camera: {source: extracted, belief: [0.9, 0.0, 0.1]}
    color_camera: {source: extracted, belief: [0.9, 0.0, 0.1]}
  failure: {step: preprocessing, errors: [{kind: missing_data, sensors: [ultrasonics]}]}
  suspects: [ultrasonics]
  tests:
    - name: "diagnostic:ultrasonics"
      outcome: confirmed
      evidence: {selftest: fail, fault: selftest_fail}
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: prune, removed: [ultrasonics], plan: door}
  fused: {support: 0.99}
