name: The only sensor of the plan dies with the lights out; the vision plan is refused by its activation condition and the infrared plan is selected
description: >
  The plan in force is the ring alone (door_sonar) and the ring dies: removing it would leave no
  body of evidence, so a new plan is selected from the sensing strategy.  The lights are known
  to be out (world.environment: light_intensity violated, as an earlier handling confirmed), so
  door_vision, whose activation conditions need light_intensity ok, is refused for that reason;
  the plans with the dead ring are refused as out of service and door_arcs for its missing
  arcs, and door_infrared (the infrared camera, which sees without light) is selected.  The
  laser is not on board, so the ring cannot be replaced by its backup.
knowledge: hallway_door
plan: door_sonar
beliefs:
  ultrasonics: [0.0, 0.0, 1.0]        # no echoes at all: missing data
  bw_camera: [0.1, 0.1, 0.8]          # evidence at hand: the cameras see little in the dark
  color_camera: [0.1, 0.1, 0.8]
  ir_camera: [0.8, 0.0, 0.2]
world:
  images:
    bw_camera: data/door_night_bw.png
    color_camera: data/door_night_color.png
    ir_camera: data/door_bw.png       # the infrared camera sees the scene regardless of the lights
  ranges: {ultrasonics: data/ring_dead.csv}
  environment: {light_intensity: violated}
  available: [ultrasonics, bw_camera, color_camera, ir_camera]   # no laser on board
expect:
  status: replanned
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: new_plan, removed: [ultrasonics], added: [ir_camera], plan: door_infrared}
  trace:
    recovery:
      refused:
        - {plan: door, why: uses out-of-service ultrasonics}
        - {plan: door_arcs, why: "needs sensors 0x1e, missing 0x18"}
        - {plan: door_vision, why: "needs light_intensity ok, it is violated"}
        - {plan: door_sonar_color, why: uses out-of-service ultrasonics}
        - {plan: door_sonar, why: excluded}
  fused: {support: 0.8}
