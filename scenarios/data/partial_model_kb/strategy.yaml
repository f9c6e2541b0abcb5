percept: hallway_door
label: Door
initial: door
plans:
  - id: door
    activation:
      sensors: [ultrasonics, bw_camera, color_camera]
    graph:
      hallway_door: [cornerness, vertical_edges, color]
      cornerness: [ultrasonics]
      vertical_edges: [bw_camera]
      color: [color_camera]
  - id: door_sonar_color
    activation:
      sensors: [ultrasonics, color_camera]
    graph:
      hallway_door: [cornerness, color]
      cornerness: [ultrasonics]
      color: [color_camera]
