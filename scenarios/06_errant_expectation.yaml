name: Errant expectation, the door is not where the planner expected it
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.0, 1.0, 0.0]        # no corner
  bw_camera: [1.0, 0.0, 0.0]          # vertical lines of a wall
  color_camera: [0.0, 1.0, 0.0]       # no fire extinguisher
world:
  images: {bw_camera: data/door_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring.csv}
  selftest: {ultrasonics: pass}
expect:
  status: planner_alerted
  tests:
    - {name: "challenge:light_intensity", outcome: denied}
    - {name: "diagnostic:ultrasonics", outcome: denied}
    - {name: "diagnostic:bw_camera", outcome: denied}
    - {name: "diagnostic:color_camera", outcome: denied}
  causes: [{type: errant_expectation, sensors: [], precondition: null}]
  recovery: {action: alert_planner, removed: [], plan: null}
  fused: null
