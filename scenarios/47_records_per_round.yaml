name: Two handling rounds, a prune then the planner; each round keeps its own recovery record and the result names the plan left in force
description: >
  Under the paper's method the b&w camera's dark image is confirmed as a light change and testing
  stops there (section 3.2.1), so the ultrasonics' own high uncertainty is not examined: the b&w
  body is pruned.  Fusion on the repaired plan fails again on the ultrasonics; the second round
  finds no cause and the planner is alerted.  The result's top-level recovery is the outcome of
  the whole handling: the plan left in force (door without the b&w camera), everything removed
  and added, each round's scheme in order; each round's own recovery record says what that round
  did (the first pruned, the second alerted the planner).
knowledge: hallway_door
method: paper
plan: door
beliefs:
  ultrasonics: [0.1, 0.1, 0.8]        # high uncertainty
  bw_camera: [0.1, 0.1, 0.8]          # high uncertainty: its image is dark
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: planner_alerted
  causes:
    - {type: environmental_change, sensors: [bw_camera], precondition: light_intensity}
    - {type: errant_expectation}
  recovery: {action: alert_planner, removed: [bw_camera], added: [], plan: door,
             schemes: [prune, alert_planner]}
  rounds:
    - {round: 1, recovery: {action: prune, removed: [bw_camera], plan: door}}
    - {round: 2, recovery: {action: alert_planner, removed: [], plan: null}}
