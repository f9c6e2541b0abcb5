name: A finding becomes a cause in a later round, once its body takes part in the failure
description: >
  The colour camera sends a blank frame (missing data); the b&w image is dark, but its body
  reports against the door with confidence, so it takes no part in this failure.  The light
  challenge finds the b&w camera below its minimum: a finding, not a cause, since for missing
  data only the failed body is a suspect.  The colour camera's diagnostic confirms a
  malfunction (a constant frame) and its body is pruned.  Fusion resumed on the ultrasonics and
  the b&w camera then fails with a high conflict: every body is now a suspect, and the b&w
  camera's finding explains its part in the conflict.  It is reused as its cause (the challenge
  is not run again) and the b&w body is pruned too, under both methods.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [1.0, 0.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]          # against the door: its edges faded in the dim light
  color_camera: [0.0, 0.0, 1.0]       # missing data: a blank frame
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_blank_bw.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  causes:
    - {type: sensor_malfunction, sensors: [color_camera]}
    - {type: environmental_change, sensors: [bw_camera], precondition: light_intensity}
  recovery: {action: prune, removed: [color_camera, bw_camera], plan: door, schemes: [prune, prune]}
  rounds:
    - round: 1
      tests:
        - {name: "challenge:light_intensity", outcome: denied, found: [bw_camera]}
        - {name: "diagnostic:color_camera", outcome: confirmed}
      findings: [{sensor: bw_camera, precondition: light_intensity}]
    - round: 2
      failure: {step: fusion, errors: [{kind: high_conflict}]}
      reuses: [{test: "challenge:light_intensity", sensor: bw_camera}]
      causes: [{type: environmental_change, sensors: [bw_camera]}]
  fused: {support: 1.0}
