name: From data alone, one sonar arc of a set of like sensors is dead; the body combined looks fine, but only that arc is pruned
description: >
  The ring of the door_arcs plan is two like sensors.  The left arc hears no echo at all (every
  reading at the 10 m maximum: missing data) while the right arc sees the corner of the Killian
  corridor's end (scans 106-111).  Combined, the body is the right arc's belief and looks fine;
  pre-processing checks each like sensor first (section 3.1), so the dead arc raises missing data
  on its own, its diagnostic confirms it and only it is pruned (section 4.3).
knowledge: hallway_door
plan: door_arcs
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {sonar_left: data/ring_left_dead.csv, sonar_right: data/ring_corner_right.csv,
           laser: data/laser_corner.csv}
expect:
  status: recovered
  beliefs:
    sonar_left: {source: extracted, belief: [0.0, 0.0, 1.0]}
    sonar_right: {source: extracted, belief: [0.9, 0.0, 0.1]}
  failure: {step: preprocessing, errors: [{kind: missing_data, sensors: [sonar_left]}]}
  suspects: [sonar_left]
  causes: [{type: sensor_malfunction, sensors: [sonar_left]}]
  recovery: {action: prune, removed: [sonar_left], plan: door_arcs}
  fused: {support: 1.0}
