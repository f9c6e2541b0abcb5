percept: trail
label: Trail ahead
initial: full
thresholds: {missing_data: 1.0, high_uncertainty: 0.75, high_conflict: 0.6}
plans:
  - id: full
    activation: {sensors: [gps, lidar, camera]}
    graph:
      trail: [position_fix, obstacle_free, path_texture]
      position_fix: [gps]
      obstacle_free: [lidar]
      path_texture: [camera]
  - id: local
    activation: {sensors: [lidar, camera], environment: {rain: ok}}
    graph:
      trail: [obstacle_free, path_texture]
      obstacle_free: [lidar]
      path_texture: [camera]
  - id: dead_reckoning
    activation: {sensors: [gps]}
    graph:
      trail: [position_fix]
      position_fix: [gps]
