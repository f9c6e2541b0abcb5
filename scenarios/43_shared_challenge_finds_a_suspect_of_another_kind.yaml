name: A light challenge brought by the b&w camera's high uncertainty finds the colour camera dark; its missing data has no environmental explanation in this knowledge base
description: >
  The b&w camera reports high uncertainty and the colour camera missing data: both are
  suspects, each under its own failure kind.  For high uncertainty the knowledge base lists an
  environmental change, so the b&w camera brings the light intensity challenge; for missing data
  it lists only a malfunction (data/partial_model_kb/hypotheses.yaml).  The challenge finds both
  images below their minimum.  The violation explains the b&w camera; for the colour camera it
  is a finding, not a cause, since no hypothesis of its failure kind is an environmental change:
  its own diagnostic still runs (and denies a malfunction: a dark image is not a broken camera),
  and it is not pruned.  The b&w body is pruned; fusion fails again on the colour camera's
  missing data.  In the second round the colour camera is the suspect again: its diagnostic ran
  already and the finding is still no cause of missing data; on the return to step 1 the
  ultrasonics' diagnostic finds nothing, and the planner is alerted, told of the finding.
knowledge: data/partial_model_kb
plan: door
beliefs:
  ultrasonics: [0.8, 0.0, 0.2]
  bw_camera: [0.1, 0.1, 0.8]          # high uncertainty
  color_camera: [0.0, 0.0, 1.0]       # missing data
world:
  images: {bw_camera: data/door_night_bw.png, color_camera: data/door_night_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: planner_alerted
  suspects: [bw_camera, color_camera, ultrasonics]
  tests:
    - {name: "challenge:light_intensity", outcome: confirmed, implicated: [bw_camera], found: [color_camera]}
    - {name: "diagnostic:bw_camera", outcome: skipped}
    - {name: "diagnostic:color_camera", outcome: denied}
    - {name: "diagnostic:ultrasonics", outcome: denied, round: 2}
  causes:
    - {type: environmental_change, sensors: [bw_camera], precondition: light_intensity}
    - {type: errant_expectation}
  findings: [{type: environmental_change, sensor: color_camera, precondition: light_intensity}]
  recovery: {action: alert_planner, removed: [bw_camera], plan: door, schemes: [prune, alert_planner]}
  rounds:
    - {round: 1, causes: [{type: environmental_change, sensors: [bw_camera]}], recovery: {action: prune}}
    - {round: 2, causes: [{type: errant_expectation}], recovery: {action: alert_planner}}
