name: The two sonar arcs of a set of like sensors conflict totally; their diagnostics find the stuck one and only it is pruned
description: >
  Driving up to the end of a Killian corridor (scans 106-111), the transducer looking straight
  ahead in the right arc sticks at 6.06 m while the end wall comes to 3.24 m: its phantom echo
  hides the corner, so the right arc says no corner while the left arc says corner, with full
  certainty each.  The conflict is within one body of evidence, so pre-processing reports a
  high conflict of the cornerness body (not a fusion conflict of every body): only the two arcs
  are suspects, the right arc's diagnostic confirms the stuck transducer and that one arc is
  pruned (section 4.3).
knowledge: hallway_door
plan: door_arcs
beliefs:
  sonar_left: [1.0, 0.0, 0.0]
  sonar_right: [0.0, 1.0, 0.0]
  bw_camera: [0.9, 0.0, 0.1]
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {sonar_left: data/ring_corner_left.csv, sonar_right: data/ring_corner_stuck_right.csv,
           laser: data/laser_corner.csv}
expect:
  status: recovered
  failure: {step: preprocessing, errors: [{kind: high_conflict, sensors: [sonar_left, sonar_right]}]}
  suspects: [sonar_left, sonar_right]
  causes: [{type: sensor_malfunction, sensors: [sonar_right]}]
  recovery: {action: prune, removed: [sonar_right], plan: door_arcs}
  fused: {support: 1.0}
