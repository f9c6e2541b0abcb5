max_rounds: 2
deadline: 5.0
cases:
  - {cause: environmental_change, precondition: rain, scheme: prune}
  - {cause: environmental_change, precondition: satellite_visibility, scheme: new_plan}
  - {cause: sensor_malfunction, sensor_type: gps, scheme: new_plan}
  - {cause: sensor_malfunction, scheme: prune}
  - {cause: errant_expectation, scheme: alert_planner}
