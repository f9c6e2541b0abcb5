diagnostics:
  - type: sonar
    function: hang:diagnostic     # never answers: sensors/hang.py beside this knowledge base
    budget: 0.6                   # seconds; the test is abandoned after this and recorded as timeout
  - {type: bw_camera, function: camera:diagnostic}
  - {type: color_camera, function: camera:diagnostic}
