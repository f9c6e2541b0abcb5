# The cache of recovery cases: cause -> recovery schemes; the first listed is the paper's (method).
# replace: attach a backup (sensors.yaml backups) in place of the failed sensor, if it is available,
#          evidence from it is at hand, its own pre-conditions hold on its own data, and it passes its diagnostic.
# prune:   remove the affected sensors (one sensor from a set of like sensors, else its body of
#          evidence); when that would leave no body of evidence, a new plan is recommended from the
#          strategy (the paper's fallback).
# new_plan, alert_planner: ask the strategy for a new plan; hand the exception to the planner.
# choose (method sfxeh): certainty (default) tries every scheme on a copy of the plan, predicts the
# fused belief with the evidence at hand, prefers one that would not fail again, a repair to a new
# plan, then the least uncertainty left (all would fail: the best, if a round remains); first: the
# first applicable scheme.  Method paper: each case's first scheme as written, whatever choose says.
choose: certainty
max_rounds: 3          # a repaired plan that fails again is handled again, at most this many rounds
deadline: 2.0          # seconds for the whole handling of one exception
restore: {interval: 1.0, passes: 3}  # over time: re-test a removed sensor every 1 s; back after 3 passes
proven_after: 10       # over time: cycles a repaired plan must fuse for its case to count as a success
cases:
  - cause: environmental_change
    precondition: light_intensity
    schemes: [prune, replace]     # the paper: prune the b&w body (Figure 6a); sfxeh: or its backup
  - cause: sensor_malfunction
    schemes: [prune, replace]
  - cause: errant_expectation
    scheme: alert_planner
  - cause: environmental_change
    precondition: sonar_echo      # an arc that hears no echo: drop it, keep its like sensor
    scheme: prune
