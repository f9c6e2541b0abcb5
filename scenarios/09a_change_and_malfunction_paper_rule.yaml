name: Dim lights and an independent ultrasonics malfunction, with the paper's termination rule (section 4.3)
description: >
  The paper stops testing at the first confirmed environmental change, so the ultrasonics
  malfunction is never tested.  Pruning the b&w camera alone would leave the faulty ultrasonics
  in total conflict with the color camera, so no recovery scheme is applicable and the planner is
  alerted.  Scenario 09b runs the same data with sfxeh's termination rule and recovers.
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
