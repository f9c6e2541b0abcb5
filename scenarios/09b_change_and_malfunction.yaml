name: Dim lights and an independent ultrasonics malfunction, found in one round (sfxeh's termination)
description: >
  Testing stops early only when the confirmed environmental changes explain every suspect; here the
  light explains the b&w camera but not the ultrasonics, so its diagnostic still runs.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.0, 1.0, 0.0]
  bw_camera: [0.0, 1.0, 0.0]
  color_camera: [1.0, 0.0, 0.0]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_dark_color.png}
  ranges: {ultrasonics: data/ring_stuck.csv}
expect:
  status: recovered
  rounds: []
  tests:
    - {name: "challenge:light_intensity", outcome: confirmed}
    - {name: "diagnostic:ultrasonics", outcome: confirmed}
    - {name: "diagnostic:bw_camera", outcome: skipped}
    - {name: "diagnostic:color_camera", outcome: denied}
  causes:
    - {type: environmental_change, sensors: [bw_camera], precondition: light_intensity}
    - {type: sensor_malfunction, sensors: [ultrasonics]}
  recovery: {action: prune, removed: [bw_camera, ultrasonics]}
  fused: {support: 1.0}
