name: Nothing confirmed among the first suspects, so classification returns to step 1
description: >
  The color camera is uncertain but healthy and the light is fine; with nothing confirmed the handler
  goes back to step 1, suspects every body, runs only the tests not yet run, and then assumes an
  errant expectation.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.9, 0.0, 0.1]
  bw_camera: [0.8, 0.1, 0.1]
  color_camera: [0.1, 0.1, 0.8]
world:
  images: {bw_camera: data/door_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: planner_alerted
  suspects: [color_camera, ultrasonics, bw_camera]
  tests:
    - {name: "challenge:light_intensity", outcome: denied}
    - {name: "diagnostic:color_camera", outcome: denied}
    - {name: "diagnostic:ultrasonics", outcome: denied}
    - {name: "diagnostic:bw_camera", outcome: denied}
  causes: [{type: errant_expectation}]
  recovery: {action: alert_planner}
