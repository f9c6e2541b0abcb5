name: A failed rain gauge cannot corroborate rain; the lidar's own diagnostic finds it stuck
knowledge: ../outdoor_rover
beliefs:
  gps: [0.9, 0.0, 0.1]
  lidar: [0.0, 0.9, 0.1]
  camera: [0.9, 0.0, 0.1]
world:
  ranges: {gps: gps_ok.csv, lidar: lidar_flat.csv, camera: camera_ok.csv, rain_gauge: rain_wet.csv}
  selftest: {rain_gauge: fail}
expect:
  status: recovered
  tests:
    - {name: "diagnostic:rain_gauge", outcome: confirmed}
    - {name: "challenge:rain", outcome: inconclusive}
    - {name: "challenge:satellite_visibility", outcome: denied}
    - {name: "diagnostic:gps", outcome: denied}
    - {name: "diagnostic:lidar", outcome: confirmed}
    - {name: "diagnostic:camera", outcome: denied}
  causes:                      # the rain gauge only corroborates: its malfunction is a finding
    - {type: sensor_malfunction, sensors: [lidar]}
  findings: [{test: "diagnostic:rain_gauge", type: sensor_malfunction, sensor: rain_gauge}]
  recovery: {action: prune, removed: [lidar]}
