# The hallway door's sensors with a near-infrared backup camera that depends on its own
# illuminator, for the scenarios of a partial causal model (hypotheses.yaml) and of a replacement
# that is not viable (recovery.yaml).  An active near-infrared camera sees in the dark only while
# its infrared illuminator lights the scene; with the illuminator off its silicon sensor sees what
# the b&w camera sees.
descriptions:
  cornerness: {label: Cornerness}
  vertical_edges: {label: Edges}
  color: {label: Color}

sensors:
  - id: ultrasonics
    type: sonar
    label: Ultrasonics
    observes: cornerness
    data: ranges
    selftest: true
  - id: bw_camera
    type: bw_camera
    label: Black and White Camera
    observes: vertical_edges
    data: image
    backups: [ir_camera]
  - id: color_camera
    type: color_camera
    label: Color Camera
    observes: color
    data: image
  - id: ir_camera
    type: ir_camera
    label: Near-Infrared Camera
    observes: vertical_edges
    data: image
