# A malfunctioning sensor is replaced by its backup (sensors.yaml backups), not pruned: the
# recovery case lists only replace, for both methods.  When the replacement is not viable (no
# backup, or one that fails its own checks) the plan cannot be repaired, and a new plan is
# selected from the sensing strategy (section 3.2.2) before the planner is alerted.
cases:
  - cause: environmental_change
    precondition: light_intensity
    scheme: prune
  - cause: sensor_malfunction
    scheme: replace
  - cause: errant_expectation
    scheme: alert_planner
