name: The loading dock with a pallet on the weight plate (a scalar sensor), every sensor healthy
description: >
  The base world of the loading dock's fault model (data/loading_dock_kb/faults.yaml): the
  plate's readings move with its load cell's noise under the pallet's 412 kg, the camera sees
  the pallet's edges; fusion finds no failure.
knowledge: data/loading_dock_kb
plan: bay
world:
  images: {dock_camera: data/door_bw.png}
  values:
    weight_plate: 412.1                          # the current reading, kg
    spare_plate: [411.6, 412.3, 411.9]           # oldest first, the current one last
  history:
    weight_plate: [412.0, 412.6, 411.7, 412.2]   # its earlier readings, oldest first
expect:
  status: no_failure
  beliefs:
    weight_plate: {source: extracted, belief: [0.9, 0.0, 0.1]}
  fused: {support: 0.99}
