name: Dim lights and an independent ultrasonics malfunction, the paper's termination with sfxeh's choice of scheme
description: >
  The paper stops testing at the first confirmed environmental change, so the ultrasonics
  malfunction is never tested.  Pruning the b&w camera alone would leave the faulty ultrasonics
  in total conflict with the color camera, so no recovery scheme is applicable and the planner is
  alerted rather than handed a plan that would fail.  Scenario 09a adds the paper's one-to-one
  recovery (a second round finds the malfunction); 09b uses sfxeh's termination and recovers at once.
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
  status: planner_alerted
  tests:
    - {name: "challenge:light_intensity", outcome: confirmed}
    - {name: "diagnostic:ultrasonics", outcome: skipped}     # the paper's rule stops here
    - {name: "diagnostic:bw_camera", outcome: skipped}
    - {name: "diagnostic:color_camera", outcome: skipped}
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: alert_planner}
  fused: null
