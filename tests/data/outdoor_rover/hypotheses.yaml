hypotheses:
  missing_data: [sensor_malfunction, environmental_change]
  high_uncertainty: [environmental_change, sensor_malfunction]
  high_conflict: [environmental_change, sensor_malfunction]
termination: explain_suspects
