# Ground truth of the Killian replay log (make_bag.py): what happens when.
# Times in seconds from the first message; absolute log time = t0 + time.
t0: 1790000000.0
events:
  - {event: dim_lights, onset: 30.0, end: 55.0, cause: environmental_change, sensor: bw_camera}
  - {event: stuck_transducer, onset: 75.0, end: 100.0, cause: sensor_malfunction, sensor: ultrasonics}
  - {event: camera_blackout, onset: 120.0, end: 140.0, cause: sensor_malfunction, sensor: bw_camera}
