# The partial causal model: which causes are candidate hypotheses for each kind of failure.
# Environmental pre-condition challenges are always tested before sensor diagnostics.
hypotheses:
  missing_data: [environmental_change, sensor_malfunction]
  high_uncertainty: [environmental_change, sensor_malfunction]
  high_conflict: [environmental_change, sensor_malfunction]

# explain_suspects: stop early only when the confirmed environmental changes explain every suspect
# (sfxeh's default, which does not miss an independent malfunction).  paper: stop at the first
# confirmed environmental change, as SFX-EH did (section 4.3).
termination: explain_suspects

# sfxeh (default): the paper's method with sfxeh's extensions (termination above, recovery by
# predicted certainty, replacement, learning).  paper: the paper's SFX-EH exactly: stop at the
# first confirmed environmental change, each recovery case's first scheme as written, no
# learning (termination and recovery.yaml's choose do not apply).  `sfxeh run/demo/shell
# --method` and a scenario's method: override it.
method: sfxeh
