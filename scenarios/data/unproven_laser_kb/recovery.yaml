cases:
  - {cause: environmental_change, precondition: sonar_echo, scheme: prune}
  - {cause: sensor_malfunction, scheme: prune}
  - {cause: errant_expectation, scheme: alert_planner}
