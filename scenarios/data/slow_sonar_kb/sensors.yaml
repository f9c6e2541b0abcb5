# The hallway door's sensors with a sonar whose diagnostic hangs: for the deadline scenarios.
descriptions:
  cornerness: {label: Cornerness}
  vertical_edges: {label: Edges}
  color: {label: Color}
sensors:
  - {id: ultrasonics, type: sonar, label: Ultrasonics, observes: cornerness, data: ranges}
  - {id: bw_camera, type: bw_camera, label: Black and White Camera, observes: vertical_edges, data: image}
  - {id: color_camera, type: color_camera, label: Color Camera, observes: color, data: image}
  - {id: sonar_rear, type: sonar, label: Rear Sonar Arc, observes: cornerness, data: ranges}
