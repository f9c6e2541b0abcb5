name: The ring goes silent and the plan it would be replaced by has a dead b&w camera, so the planner is alerted
description: >
  Departure 8 of issue 13.  As in scenario 08, the only sensor of the plan fails (a dead ring:
  no echoes) and pruning it would leave no body of evidence, so a new plan is asked of the
  sensing strategy: door_vision.  Its b&w camera was not in the failed plan, so before the plan
  is recommended the camera's own data is checked: its light challenge is inconclusive (a
  constant frame says nothing of the light) and its diagnostic confirms that the camera is
  dead (the frame is constant), so door_vision is refused.  The b&w camera goes
  out of service and no other plan can be activated without it or the ring: the planner is
  alerted with the reason.  The beliefs at hand for the cameras are what they reported before
  the b&w camera died; they used to be fused without the check.
knowledge: hallway_door
plan: door_sonar
beliefs:
  ultrasonics: [0.0, 0.0, 1.0]        # no echoes at all: missing data
  bw_camera: [0.8, 0.1, 0.1]          # stale: reported before the camera died
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/door_blank_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring_dead.csv}
  available: [ultrasonics, bw_camera, color_camera]   # the robot as configured (no split ring)
expect:
  status: planner_alerted
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: alert_planner, removed: [], added: []}
  trace:
    recovery:
      candidates:
        - {schemes: {"sensor_malfunction:ultrasonics": prune}, applicable: false}
        - {schemes: {"sensor_malfunction:ultrasonics": replace}, applicable: false}
        - {schemes: {"sensor_malfunction:ultrasonics": new_plan}, applicable: false, plan: door_vision}
        - {schemes: {"sensor_malfunction:ultrasonics": new_plan}, applicable: false, plan: null}
