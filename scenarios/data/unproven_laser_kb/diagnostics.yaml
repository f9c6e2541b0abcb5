diagnostics:
  - type: sonar
    function: ultrasonics:diagnostic
    params: {min_range: 0.15, max_range: 10.0, stuck_scans: 5, max_dropout: 0.25}
  - type: laser
    function: laser_check:diagnostic     # sensors/laser_check.py beside this knowledge base
    params: {min_range: 0.05, max_range: 50.0, stuck_scans: 8, max_dropout: 0.25}
