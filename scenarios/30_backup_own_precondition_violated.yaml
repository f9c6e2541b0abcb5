name: Dim lights; the near-infrared backup's own frames are dark (its illuminator is off), so it is refused and the b&w camera is pruned
description: >
  Departure 6 of issue 13.  The b&w camera's backup, a near-infrared camera, depends on its own
  pre-condition, ir_illumination, which classification never tested (no camera of the plan
  depends on it).  Before the backup may replace the b&w camera, that challenge runs on the
  backup's own frame: its mean, 72.6, is below 110, so the backup is refused with the reason
  (it still passes its diagnostic: dim is not broken, and so it used to replace the b&w camera)
  and pruning the b&w camera is the repair.
knowledge: data/near_ir_kb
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
    ir_camera: data/door_dark_bw.png    # illuminator off: it sees what the b&w camera sees
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: recovered
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: prune, removed: [bw_camera], added: []}
  fused: {support: 0.87, dontknow: 0.10}
  trace:
    recovery:
      candidates:
        - {schemes: {"environmental_change:light_intensity": prune}, applicable: true, chosen: true}
        - {schemes: {"environmental_change:light_intensity": replace}, applicable: false, chosen: false}
