name: Dim lights and an independent ultrasonics malfunction, the paper's termination with sfxeh's choice of scheme
description: >
  The paper stops testing at the first confirmed environmental change, so the first round never
  tests the ultrasonics malfunction.  Pruning the b&w camera alone is predicted to leave the faulty
  ultrasonics in total conflict with the color camera; it is applied all the same, since handling
  rounds remain, and the second round (the paper's loop back to fusion) finds the malfunction, as
  under the paper's method (scenario 09a).  On the last round (max_rounds in recovery.yaml) the
  same repair would be refused and the planner alerted.  Scenario 09b uses sfxeh's termination
  and finds both causes in one round.
knowledge: hallway_door
termination: paper
plan: door
beliefs:
  ultrasonics: [0.0, 1.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_dark_color.png}
  ranges: {ultrasonics: data/ring_stuck.csv}
expect:
  status: recovered
  rounds:
    - tests:
        - {name: "challenge:light_intensity", outcome: confirmed}
        - {name: "diagnostic:ultrasonics", outcome: skipped}     # the paper's rule stops here
        - {name: "diagnostic:bw_camera", outcome: skipped}
        - {name: "diagnostic:color_camera", outcome: skipped}
      causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
      recovery: {action: prune, removed: [bw_camera]}
      resumed: {failure: {step: fusion}}
    - tests:
        - {name: "diagnostic:ultrasonics", outcome: confirmed}
        - {name: "diagnostic:color_camera", outcome: denied}
      causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
      recovery: {action: prune, removed: [ultrasonics]}
  recovery: {action: prune, removed: [bw_camera, ultrasonics]}
  fused: {support: 1.0}
