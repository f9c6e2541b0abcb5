name: From data alone, a corridor with no door - every test denied, the planner is alerted
knowledge: hallway_door
plan: door
world:
  images: {bw_camera: data/lockers_bw.png, color_camera: data/lockers_color.png}
  ranges: {ultrasonics: data/ring_straight.csv}
expect:
  status: planner_alerted
  beliefs:
    color_camera: {source: extracted, belief: [0.0, 0.8, 0.2]}
    ultrasonics: {source: extracted, belief: [0.0, 0.8, 0.2]}
  causes: [{type: errant_expectation}]
  recovery: {action: alert_planner}
