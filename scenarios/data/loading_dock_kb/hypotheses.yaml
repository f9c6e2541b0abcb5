hypotheses:
  missing_data: [environmental_change, sensor_malfunction]
  high_uncertainty: [environmental_change, sensor_malfunction]
  high_conflict: [environmental_change, sensor_malfunction]
