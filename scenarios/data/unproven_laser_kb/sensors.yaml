# The two sonar arcs of the hallway door's ring and the laser range finder that corroborates
# their echoes (as knowledge/hallway_door), with a laser diagnostic that needs eight scans to
# clear the laser (diagnostics.yaml): the scenario's six scans leave it unchecked.
descriptions:
  cornerness: {label: Cornerness}
sensors:
  - {id: sonar_left, type: sonar, label: Left Sonar Arc, observes: cornerness, data: ranges,
     group: sonar_arcs}
  - {id: sonar_right, type: sonar, label: Right Sonar Arc, observes: cornerness, data: ranges,
     group: sonar_arcs}
  - {id: laser, type: laser, label: Laser Range Finder, observes: cornerness, data: ranges}
