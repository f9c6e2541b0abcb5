percept: corner
label: Corner
initial: arcs
plans:
  - id: arcs
    activation: {sensors: [sonar_left, sonar_right]}
    graph:
      corner: [cornerness]
      cornerness: [sonar_left, sonar_right]
