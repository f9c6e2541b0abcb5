name: The same smooth wall, but the laser that would corroborate it is dead; the challenge is inconclusive, not corroborated
description: >
  Scenario 26 with a laser range finder whose receiver died: every beam reads its 50 m maximum.
  Had the sonar_echo challenge trusted it, the laser would have seen no wall where the right
  arc is silent and denied the change.  Its diagnostic runs first, as the diagnostic of every
  sensor a challenge uses actively does, and confirms the laser's malfunction, so the challenge
  is recorded as inconclusive without running: no environmental change is corroborated, the
  right arc's own diagnostic finds it working, and with nothing confirmed the exception goes to
  the planner.  The dead laser is the corroborator, not a suspect of this failure.
knowledge: hallway_door
plan: door_arcs
beliefs:
  sonar_left: [0.8, 0.0, 0.2]
  sonar_right: [0.1, 0.1, 0.8]       # four of its twelve transducers hear nothing: little to go on
  bw_camera: [0.9, 0.0, 0.1]
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {sonar_left: data/ring_corner_left.csv, sonar_right: data/ring_corner_right_silent.csv,
           laser: data/laser_corner_dead.csv}
expect:
  status: planner_alerted
  failure: {step: preprocessing, errors: [{kind: high_uncertainty, sensors: [sonar_right]}]}
  recovery: {action: alert_planner, removed: [], added: []}
  fused: null
  causes: [{type: errant_expectation}]      # the dead laser only corroborates: not a cause
  findings: [{test: "diagnostic:laser", type: sensor_malfunction, sensor: laser}]
