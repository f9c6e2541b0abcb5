# One diagnostic per sensor type.
diagnostics:
  - type: weight_plate
    function: scalar:diagnostic
    # a 2,000 kg plate; a load cell's noise moves its last digits, so 5 equal readings are stuck
    params: {min: -5.0, max: 2000.0, stuck_readings: 5, max_invalid: 0.5}
  - type: bw_camera
    function: camera:diagnostic
    params: {min_std: 2.0, max_saturated: 0.5}
