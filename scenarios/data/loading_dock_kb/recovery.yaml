# A malfunctioning plate is replaced by the spare; otherwise pruned.
cases:
  - cause: environmental_change
    precondition: light_intensity
    scheme: prune
  - cause: sensor_malfunction
    schemes: [replace, prune]
  - cause: errant_expectation
    scheme: alert_planner
