name: Few satellites in view; the GPS's recovery case asks for a new plan
knowledge: ../outdoor_rover
beliefs:
  gps: [0.1, 0.1, 0.8]
  lidar: [0.8, 0.1, 0.1]
  camera: [0.8, 0.1, 0.1]
world:
  ranges: {gps: gps_few.csv, lidar: lidar_ok.csv, camera: camera_ok.csv, rain_gauge: rain_dry.csv}
expect:
  status: replanned
  suspects: [gps]
  causes: [{type: environmental_change, sensors: [gps], precondition: satellite_visibility}]
  recovery: {action: new_plan, plan: local, removed: [gps]}
