# The cache of recovery cases: cause -> recovery scheme.
# prune: remove the affected sensors (one sensor from a set of like sensors, else its body of
# evidence); when that would leave no body of evidence, a new plan is recommended from the strategy.
max_rounds: 3          # a repaired plan that fails again is handled again, at most this many rounds
deadline: 2.0          # seconds for the whole handling of one exception
cases:
  - cause: environmental_change
    precondition: light_intensity
    scheme: prune
  - cause: sensor_malfunction
    scheme: prune
  - cause: errant_expectation
    scheme: alert_planner
