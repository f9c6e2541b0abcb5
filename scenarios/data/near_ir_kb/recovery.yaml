# As the shipped hallway_door: the paper's scheme first (prune), then sfxeh's replacement.
cases:
  - cause: environmental_change
    precondition: light_intensity
    schemes: [prune, replace]
  - cause: sensor_malfunction
    schemes: [prune, replace]
  - cause: errant_expectation
    scheme: alert_planner
