diagnostics:
  - type: sonar
    function: ultrasonics:diagnostic
    params: {min_range: 0.15, max_range: 10.0, stuck_scans: 5, max_dropout: 0.25}
  - type: bw_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
  - type: color_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
  - type: ir_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
