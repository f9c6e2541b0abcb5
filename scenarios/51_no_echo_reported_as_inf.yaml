name: The right arc's silent transducers reported as REP 117's +inf (no return) read as no echo, as the firmware's 10 m did
description: >
  Scenario 26 with the ring as a REP 117 driver reports it: the four transducers of the right
  arc whose pings the smooth wall reflects away read +inf (no return) instead of the Polaroid
  firmware's 10 m maximum.  +inf is information, not a fault: the range file says it as `inf`,
  the challenge reads it as no echo, the laser (diagnosed first) sees the wall there, and the
  outcome is scenario 26's: the echo pre-condition is violated for the right arc, which is
  pruned.
knowledge: hallway_door
plan: door_arcs
beliefs:
  sonar_left: [0.8, 0.0, 0.2]
  sonar_right: [0.1, 0.1, 0.8]       # four of its twelve transducers hear nothing: little to go on
  bw_camera: [0.9, 0.0, 0.1]
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {sonar_left: data/ring_corner_left.csv, sonar_right: data/ring_corner_right_silent_inf.csv,
           laser: data/laser_corner.csv}
expect:
  status: recovered
  failure: {step: preprocessing, errors: [{kind: high_uncertainty, sensors: [sonar_right]}]}
  suspects: [sonar_right]
  tests:
    - {name: "diagnostic:laser", outcome: denied}
    - {name: "challenge:sonar_echo", outcome: confirmed, implicated: [sonar_right]}
    - {name: "diagnostic:sonar_right", outcome: skipped}
  causes: [{type: environmental_change, precondition: sonar_echo, sensors: [sonar_right]}]
  recovery: {action: prune, removed: [sonar_right], plan: door_arcs}
  fused: {support: 1.0}
