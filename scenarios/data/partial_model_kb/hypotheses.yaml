# A partial causal model narrower than the hallway door's: a camera that reports missing data
# (no frame at all, or none it can read) has no environmental explanation here, only a
# malfunction; dim light leaves a picture, so it shows as high uncertainty or a conflict.
hypotheses:
  missing_data: [sensor_malfunction]
  high_uncertainty: [environmental_change, sensor_malfunction]
  high_conflict: [environmental_change, sensor_malfunction]
