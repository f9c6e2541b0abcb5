percept: hallway_door
label: Door
initial: door
plans:
  - id: door_two_sonars
    activation: {sensors: [ultrasonics, sonar_rear, bw_camera, color_camera]}
    graph:
      hallway_door: [cornerness, vertical_edges, color]
      cornerness: [ultrasonics, sonar_rear]
      vertical_edges: [bw_camera]
      color: [color_camera]
  - id: door
    activation: {sensors: [ultrasonics, bw_camera, color_camera]}
    graph:
      hallway_door: [cornerness, vertical_edges, color]
      cornerness: [ultrasonics]
      vertical_edges: [bw_camera]
      color: [color_camera]
