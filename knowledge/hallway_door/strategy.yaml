# The sensing strategy for the hallway-door percept (section 4.1).
percept: hallway_door
label: Door
initial: door
rate: 10                   # cycles per second of a perceptual process (sfxeh.process, replay)
thresholds:
  missing_data: 1.0        # dontknow == 1.0: missing data
  high_uncertainty: 0.7    # 0.7 <= dontknow < 1.0: high uncertainty
  high_conflict: 0.5       # Dempster conflict K above this: high conflict
plans:
  # The paper's plan: all three sensors.
  - id: door
    activation:
      sensors: [ultrasonics, bw_camera, color_camera]
    graph:
      hallway_door: [cornerness, vertical_edges, color]
      cornerness: [ultrasonics]
      vertical_edges: [bw_camera]
      color: [color_camera]
  # The same with the ring as two like sensors.
  - id: door_arcs
    activation:
      sensors: [sonar_left, sonar_right, bw_camera, color_camera]
    graph:
      hallway_door: [cornerness, vertical_edges, color]
      cornerness: [sonar_left, sonar_right]
      vertical_edges: [bw_camera]
      color: [color_camera]
  # Fall-back plans, for plan re-selection.
  - id: door_vision
    activation:
      sensors: [bw_camera, color_camera]
      environment: {light_intensity: ok}
    graph:
      hallway_door: [vertical_edges, color]
      vertical_edges: [bw_camera]
      color: [color_camera]
  - id: door_sonar_color
    activation:
      sensors: [ultrasonics, color_camera]
    graph:
      hallway_door: [cornerness, color]
      cornerness: [ultrasonics]
      color: [color_camera]
  - id: door_sonar
    activation:
      sensors: [ultrasonics]
    graph:
      hallway_door: [cornerness]
      cornerness: [ultrasonics]
  # With the lights out: the infrared camera sees the door frame's edges regardless of the light.
  - id: door_infrared
    activation:
      sensors: [ir_camera]
    graph:
      hallway_door: [vertical_edges]
      vertical_edges: [ir_camera]
