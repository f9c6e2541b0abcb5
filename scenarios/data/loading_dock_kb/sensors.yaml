# A loading dock's "pallet present" percept: a weight plate under the bay (a scalar sensor: one
# number per reading, its load in kg), a spare plate beside it, and a camera over the bay.
descriptions:
  load: {label: Load}                    # the weight on the bay's plate
  vertical_edges: {label: Edges}         # the pallet's and the load's vertical edges
sensors:
  - id: weight_plate
    type: weight_plate
    label: Weight Plate
    observes: load
    data: scalar                  # one reading per message: kg (std_msgs/msg/Float64)
    history: 5                    # earlier readings kept, for the stuck test over time
    backups: [spare_plate]
    extractor: {function: scalar:level, params: {low: 20.0, high: 150.0}}
    topic: /dock/weight_plate/load
  - id: spare_plate
    type: weight_plate
    label: Spare Weight Plate
    observes: load
    data: scalar
    history: 5
    extractor: {function: scalar:level, params: {low: 20.0, high: 150.0}}
    topic: /dock/spare_plate/load
  - id: dock_camera
    type: bw_camera
    label: Dock Camera
    observes: vertical_edges
    data: image
    extractor: {function: camera:vertical_edges}
    topic: /dock/camera/image_raw/compressed
