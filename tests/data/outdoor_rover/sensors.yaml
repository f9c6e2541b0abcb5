# A small outdoor rover, unrelated to the hallway door: proves the engine is domain-independent.
descriptions:
  position_fix: {label: Position fix}
  obstacle_free: {label: Clear path}
  path_texture: {label: Path texture}
  wetness: {label: Wetness}
sensors:
  - {id: gps, type: gps, label: GPS, observes: position_fix, data: ranges}      # rows: satellites, hdop
  - {id: lidar, type: lidar, label: Lidar, observes: obstacle_free, data: ranges}
  - {id: camera, type: rgb_camera, label: Camera, observes: path_texture, data: ranges}  # rows: mean, contrast
  - {id: rain_gauge, type: rain_gauge, label: Rain gauge, observes: wetness, data: ranges, selftest: true}
