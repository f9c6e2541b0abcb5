name: A smooth wall swallows the right arc's pings; the laser, used actively and diagnosed first, corroborates the environmental change
description: >
  Driving up to the end of a Killian corridor (scans 106-111), four transducers of the right
  sonar arc meet the right-hand wall 41 to 63 degrees off its normal; the wall is smooth, the
  pings are reflected away and those transducers read their 10 m maximum, so the arc's belief
  is highly uncertain.  The arcs depend on the sonar_echo pre-condition, whose challenge uses
  the laser range finder actively: the laser's own diagnostic runs first and passes, then the
  challenge finds the four silent transducers where the laser sees the wall 0.9 to 2.0 m away.
  The change explains the right arc (its diagnostic is skipped) and that arc is pruned.
knowledge: hallway_door
plan: door_arcs
beliefs:
  sonar_left: [0.8, 0.0, 0.2]
  sonar_right: [0.1, 0.1, 0.8]       # four of its twelve transducers hear nothing: little to go on
  bw_camera: [0.9, 0.0, 0.1]
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {sonar_left: data/ring_corner_left.csv, sonar_right: data/ring_corner_right_silent.csv,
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
