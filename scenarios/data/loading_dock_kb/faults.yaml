# The fault model of the loading dock's fault-injection campaigns (sfxeh campaign;
# knowledge/README.md, faults.yaml): what can go wrong with its weight plate, injected into the
# readings of the healthy scenario below.  The handler never reads this file.
max_faults: 1
bases:
  - scenario: 54_weight_plate_healthy.yaml    # shipped: a pallet on the plate, every sensor healthy
    truth: present
faults:
  - id: healthy
    cause: none
    rate: 0.25
  - id: plate_stuck                       # the load cell stopped updating at empty
    cause: sensor_malfunction
    sensor: weight_plate
    rate: 0.25
    injector: scalar:stuck
    params: {value: 0.0}
  - id: plate_dropout                     # the driver publishes NaN: no reading
    cause: sensor_malfunction
    sensor: weight_plate
    rate: 0.25
    injector: scalar:dropout
  - id: plate_drift                       # calibration drift: reads 400 kg light, with noise
    cause: sensor_malfunction
    sensor: weight_plate
    rate: 0.25
    injector: scalar:offset
    params: {offset: -400.0, sigma: {uniform: [0.0, 1.0]}, seed: {integer: [0, 1000]}}
