diagnostics:
  - {type: gps, function: rover:flatline_diagnostic}
  - {type: lidar, function: rover:flatline_diagnostic}
  - {type: rgb_camera, function: rover:flatline_diagnostic}
  - {type: rain_gauge, function: rover:gauge_diagnostic}
