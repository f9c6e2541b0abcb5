name: Rain degrades the lidar and the camera; the gauge is diagnosed before it corroborates
knowledge: ../outdoor_rover
beliefs:
  gps: [0.9, 0.0, 0.1]
  lidar: [0.0, 0.9, 0.1]
  camera: [0.9, 0.0, 0.1]
world:
  ranges: {gps: gps_ok.csv, lidar: lidar_ok.csv, camera: camera_ok.csv, rain_gauge: rain_wet.csv}
  selftest: {rain_gauge: pass}
expect:
  status: recovered
  tests:
    - {name: "diagnostic:rain_gauge", outcome: denied}
    - {name: "challenge:rain", outcome: confirmed}
    - {name: "challenge:satellite_visibility", outcome: denied}
    - {name: "diagnostic:gps", outcome: denied}            # gps is not explained by rain
    - {name: "diagnostic:lidar", outcome: skipped}
    - {name: "diagnostic:camera", outcome: skipped}
  causes: [{type: environmental_change, sensors: [lidar, camera], precondition: rain}]
  recovery: {action: prune, removed: [lidar, camera]}
  fused: {support: 0.9}
