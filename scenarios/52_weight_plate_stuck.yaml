name: A weight plate (a scalar sensor) stuck at empty while a pallet stands on it; its diagnostic finds it stuck and the spare plate replaces it
description: >
  The loading dock's plate sends one number per reading, its load in kg (sensors.yaml data:
  scalar).  Its load cell stopped updating at 0.0 kg: the current reading and the four earlier
  ones it keeps (history: 5) are all exactly 0.0, where a live cell's noise moves its last
  digits.  The camera sees the pallet's edges, the plate says the bay is empty: high conflict.
  The plate's diagnostic (scalar:diagnostic) confirms it stuck, the camera's denies a
  malfunction, and the spare plate, whose readings move under the pallet's 412 kg, replaces it.
knowledge: data/loading_dock_kb
plan: bay
world:
  images: {dock_camera: data/door_bw.png}
  values:
    weight_plate: 0.0                          # the current reading, kg
    spare_plate: [411.6, 412.3, 411.9]          # oldest first, the current one last
  history:
    weight_plate: [0.0, 0.0, 0.0, 0.0]         # its earlier readings, oldest first
expect:
  status: recovered
  beliefs:
    weight_plate: {source: extracted, belief: [0.0, 0.9, 0.1]}
    spare_plate: {source: extracted, belief: [0.9, 0.0, 0.1]}
  failure: {step: fusion, errors: [{kind: high_conflict, sensors: [weight_plate, dock_camera]}]}
  causes: [{type: sensor_malfunction, sensors: [weight_plate], scheme: replace}]
  recovery: {action: replace, removed: [weight_plate], added: [spare_plate], plan: bay}
  fused: {support: 0.99}
