name: The laser's diagnostic is inconclusive, so the sonar echo challenge that uses it actively is not trusted
description: >
  The right sonar arc's belief is highly uncertain: four of its transducers read their maximum
  where a smooth wall reflects the pings away (the data of scenario 26).  The sonar_echo
  challenge uses the laser range finder actively, so the laser's diagnostic runs first; this
  knowledge base's laser diagnostic needs eight scans to clear the laser and has six, so it is
  inconclusive.  A sensor used actively "must be checked out by a sensor diagnostic function
  first" (section 3.2.1): one that was not cleared is not trusted, so the challenge is not run
  (inconclusive, blocked by the laser) and the arc's own diagnostic decides.  It finds nothing,
  classification returns to step 1, and with no cause confirmed the planner is alerted, under
  both methods.
knowledge: data/unproven_laser_kb
plan: arcs
beliefs:
  sonar_left: [0.8, 0.0, 0.2]
  sonar_right: [0.1, 0.1, 0.8]
world:
  ranges: {sonar_left: data/ring_corner_left.csv, sonar_right: data/ring_corner_right_silent.csv,
           laser: data/laser_corner.csv}
expect:
  status: planner_alerted
  suspects: [sonar_right, sonar_left]
  tests:
    - {name: "diagnostic:laser", outcome: inconclusive}
    - {name: "challenge:sonar_echo", outcome: inconclusive, not_run: unfit_corroborator, blocked_by: laser}
    - {name: "diagnostic:sonar_right", outcome: denied}
    - {name: "diagnostic:sonar_left", outcome: denied}
  causes: [{type: errant_expectation}]
