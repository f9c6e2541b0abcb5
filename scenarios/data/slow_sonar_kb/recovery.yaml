deadline: 1.0          # seconds for the whole handling
cases:
  - {cause: environmental_change, precondition: light_intensity, scheme: prune}
  - {cause: sensor_malfunction, scheme: prune}
  - {cause: errant_expectation, scheme: alert_planner}
