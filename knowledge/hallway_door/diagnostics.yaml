# One diagnostic per sensor type; each is a function of a sensor module in sensors/.
diagnostics:
  - type: sonar
    function: ultrasonics:diagnostic
    # stuck_scans 5: of the Killian log's healthy windows 3 flags ~30% (walls read steady), 5 ~6%; near 4.0 (echoes lost within 4 m): dead arcs in 0.49% (0.31% at 3 m).
    params: {min_range: 0.15, max_range: 10.0, stuck_scans: 5, max_dropout: 0.25, near: 4.0}
  - type: bw_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
  - type: color_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
  - type: ir_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
  - type: laser
    function: ultrasonics:diagnostic
    params: {min_range: 0.05, max_range: 50.0, stuck_scans: 5, max_dropout: 0.25, min_run: 30}  # a dead arc as wide as the ring's (two 15-degree transducers): 30 one-degree beams; a few losing an echo is glass
