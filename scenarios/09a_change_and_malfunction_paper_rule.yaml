name: Dim lights and an independent ultrasonics malfunction, with the paper's rules (section 4.3)
description: >
  The paper stops testing at the first confirmed environmental change, so the first round misses
  the ultrasonics malfunction, and maps each cause to one recovery scheme without predicting its
  outcome.  Pruning the b&w camera leaves the faulty ultrasonics in conflict with the color camera;
  the repaired plan fails again and a second round of exception handling finds the malfunction.
  Scenario 09b finds both causes in one round.
knowledge: hallway_door
method: paper             # the paper's SFX-EH: stop at the first confirmed environmental change,
                          # each cause's first scheme as written, no prediction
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
      causes: [{type: environmental_change, sensors: [bw_camera]}]
      recovery: {action: prune, removed: [bw_camera]}
      resumed: {failure: {step: fusion}}
    - tests:
        - {name: "diagnostic:ultrasonics", outcome: confirmed}
        - {name: "diagnostic:color_camera", outcome: denied}
      causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
      recovery: {action: prune, removed: [ultrasonics]}
  recovery: {action: prune, removed: [bw_camera, ultrasonics]}
  fused: {support: 1.0}
