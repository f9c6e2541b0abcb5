name: Dim lights; the b&w camera is replaced by its infrared backup, which leaves less uncertainty
description: >
  Beyond the paper: the light-intensity case lists [prune, replace].  Both would end the conflict;
  replacing the b&w camera with the infrared camera (available, no light pre-condition, passes its
  diagnostic) is predicted to leave dontknow 0.02 against 0.10 for pruning, so it is chosen.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.7, 0.0, 0.3]
  bw_camera: [0.0, 0.9, 0.1]
  color_camera: [0.6, 0.1, 0.3]
  ir_camera: [0.8, 0.0, 0.2]          # evidence at hand from the backup
world:
  images:
    bw_camera: data/door_dark_bw.png
    color_camera: data/door_dark_color.png
    ir_camera: data/door_bw.png       # the infrared camera sees the scene regardless of the lights
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: replace, removed: [bw_camera], added: [ir_camera], plan: door}
  fused: {support: 0.97, dontknow: 0.02}
  trace:
    recovery:
      candidates:
        - {schemes: {"environmental_change:light_intensity": prune}, applicable: true, chosen: false, predicted: {dontknow: 0.10}}
        - {schemes: {"environmental_change:light_intensity": replace}, applicable: true, chosen: true, predicted: {dontknow: 0.02}}
