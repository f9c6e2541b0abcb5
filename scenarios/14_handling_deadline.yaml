name: The handling deadline passes with nothing confirmed; the planner gets the partial classification
description: >
  Lights are fine and both sonar diagnostics hang.  The first is abandoned at its budget (0.6 s),
  the second at the handling deadline (1.0 s); the rest are skipped and, with no environmental
  change confirmed, the planner is alerted with what is known.
knowledge: data/slow_sonar_kb
plan: door_two_sonars
beliefs:
  ultrasonics: [0.0, 1.0, 0.0]
  sonar_rear: [0.0, 1.0, 0.0]
  bw_camera: [1.0, 0.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring.csv, sonar_rear: data/ring.csv}
expect:
  status: planner_alerted
  tests:
    - {name: "challenge:light_intensity", outcome: denied}
    - {name: "diagnostic:ultrasonics", outcome: timeout}
    - {name: "diagnostic:sonar_rear", outcome: timeout}
    - {name: "diagnostic:bw_camera", outcome: skipped}
    - {name: "diagnostic:color_camera", outcome: skipped}
  causes: []                              # not assumed errant: the handler ran out of time
  recovery: {action: alert_planner}
