# The robot Clementine (Denning MRV-III) of section 4.1, and the descriptions of the hallway door.
descriptions:
  cornerness: {label: Cornerness}          # the corner beside the door, from the sonar ring
  vertical_edges: {label: Edges}           # strong vertical lines of the door frame and walls
  color: {label: Color}                    # the red fire extinguisher beside the door
stale_after: {default: 1.0, sonar: 5.0, laser: 5.0}  # s: older data is stale (the log's laser: 2.4 s)
sensors:
  - id: ultrasonics
    type: sonar
    label: Ultrasonics
    # The paper simulator's names for it (--style paper): Figures 5b, 6a and 6b.
    display: {type: ultrasonics, node: ultrasonics, sensor: Ultrasonics,
              diagnostic: Ultrasonic diagnostic}
    observes: cornerness
    data: ranges
    range: {min: 0.15, max: 10.0}  # m: the Polaroid 6500's; readings outside are invalid
    selftest: true
    backups: [laser]              # replacement when the ring malfunctions (beyond the paper)
    extractor: {function: ultrasonics:cornerness}   # belief from a ring scan, when none is entered
    # In a robot log (`sfxeh replay`): 24 sensor_msgs/msg/Range topics, transducer 0 (the
    # robot's right) first, and the driver's DiagnosticArray as the on-board self-test.
    topic:
      name: [/sonar/range_00, /sonar/range_01, /sonar/range_02, /sonar/range_03, /sonar/range_04, /sonar/range_05, /sonar/range_06, /sonar/range_07, /sonar/range_08, /sonar/range_09, /sonar/range_10, /sonar/range_11, /sonar/range_12, /sonar/range_13, /sonar/range_14, /sonar/range_15, /sonar/range_16, /sonar/range_17, /sonar/range_18, /sonar/range_19, /sonar/range_20, /sonar/range_21, /sonar/range_22, /sonar/range_23]
      selftest: /sonar/diagnostics
      status: sonar driver
  - id: bw_camera
    type: bw_camera
    label: Black and White Camera
    display: {type: black and white camera, node: black and white camera,
              diagnostic: B and W camera diagnostic, violation: B&W}
    observes: vertical_edges
    data: image
    backups: [ir_camera]          # sees the door frame's edges in the dark
    extractor: {function: camera:vertical_edges}    # no auto-gain: edges fade in dim light
    topic: /bw_camera/image_raw/compressed
  - id: color_camera
    type: color_camera
    label: Color Camera
    # The Sony colour camcorder of section 4.1: Figure 5b lists its body of evidence as "color
    # camcorder", Figure 6a its node as "color camera", Figure 6b its sensor as "Sony- Videocam".
    display: {type: color camcorder, node: color camera, sensor: Sony- Videocam,
              diagnostic: Color camera diagnostic}
    observes: color
    data: image
    extractor: {function: camera:red_region}        # the camcorder's auto-gain runs first
    topic: /color_camera/image_raw/compressed
  # The ring split into two like sensors (front-left and front-right arcs), for plans that
  # can drop one arc and keep the other.
  - id: sonar_left
    type: sonar
    label: Left Sonar Arc
    observes: cornerness
    data: ranges
    range: {min: 0.15, max: 10.0}
    group: sonar_arcs
    extractor: {function: ultrasonics:cornerness, params: {span: [-0.5, 89.5]}}
    topic: [/sonar/range_12, /sonar/range_13, /sonar/range_14, /sonar/range_15, /sonar/range_16, /sonar/range_17, /sonar/range_18, /sonar/range_19, /sonar/range_20, /sonar/range_21, /sonar/range_22, /sonar/range_23]
  - id: sonar_right
    type: sonar
    label: Right Sonar Arc
    observes: cornerness
    data: ranges
    range: {min: 0.15, max: 10.0}
    group: sonar_arcs
    extractor: {function: ultrasonics:cornerness, params: {span: [-90.5, -0.5]}}
    topic: [/sonar/range_00, /sonar/range_01, /sonar/range_02, /sonar/range_03, /sonar/range_04, /sonar/range_05, /sonar/range_06, /sonar/range_07, /sonar/range_08, /sonar/range_09, /sonar/range_10, /sonar/range_11]
  # Backups, attached by the replace scheme (the infrared camera is also the plan door_infrared).
  - id: ir_camera
    type: ir_camera
    label: Infrared Camera
    observes: vertical_edges
    data: image
    extractor: {function: camera:vertical_edges}
  - id: laser
    type: laser
    label: Laser Range Finder
    observes: cornerness
    data: ranges
    range: {min: 0.05, max: 50.0}  # m: the Killian log's laser
    extractor: {function: ultrasonics:cornerness, params: {max_range: 50.0}}
    topic: /scan
