# The sensing strategy for the pallet-present percept.
percept: pallet_present
label: Pallet
initial: bay
rate: 10
thresholds:
  missing_data: 1.0
  high_uncertainty: 0.7
  high_conflict: 0.5
plans:
  - id: bay
    activation:
      sensors: [weight_plate, dock_camera]
    graph:
      pallet_present: [load, vertical_edges]
      load: [weight_plate]
      vertical_edges: [dock_camera]
  - id: bay_plate
    activation:
      sensors: [weight_plate]
    graph:
      pallet_present: [load]
      load: [weight_plate]
