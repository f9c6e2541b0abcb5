name: A weight plate's driver sends NaN (no reading, invalid as REP 117 has it); missing data, its diagnostic finds the dropout and the spare plate replaces it
description: >
  The plate's driver publishes NaN on its std_msgs/msg/Float64 topic when the load cell does not
  answer.  NaN is no reading, never a number: the extractor (scalar:level) finds no valid reading
  and gives total ignorance, which is missing data; the plate's diagnostic finds more than half
  of its readings invalid (a dropout), and the spare plate replaces it.
knowledge: data/loading_dock_kb
plan: bay
world:
  images: {dock_camera: data/door_bw.png}
  values:
    weight_plate: .nan                         # the driver had no reading
    spare_plate: [411.6, 412.3, 411.9]
  history:
    weight_plate: [412.2, 411.8, .nan, .nan]   # earlier readings, oldest first
expect:
  status: recovered
  beliefs:
    weight_plate: {source: extracted, belief: [0.0, 0.0, 1.0]}
  failure: {step: preprocessing, errors: [{kind: missing_data, sensors: [weight_plate]}]}
  causes: [{type: sensor_malfunction, sensors: [weight_plate], scheme: replace}]
  recovery: {action: replace, removed: [weight_plate], added: [spare_plate], plan: bay}
  fused: {support: 0.99}
