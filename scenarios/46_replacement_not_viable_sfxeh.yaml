name: The b&w camera dies and its backup's own frames are dark; the replacement is not viable, so a new plan is selected from the sensing strategy (sfxeh's method)
description: >
  The b&w camera sends a blank frame and reports missing data; its diagnostic confirms a
  malfunction (a constant frame).  This knowledge base's recovery case for a malfunction is
  replace (data/partial_model_kb/recovery.yaml).  The backup, a near-infrared camera whose
  illuminator is off, fails its own pre-condition ir_illumination on its own frame (mean 72.6,
  below 110), so the replacement is refused.  A repair that is not viable signals the
  configuration module "to select a new plan from its sensing strategy" (section 3.2.2): the
  strategy's door_sonar_color plan, which needs neither camera of the b&w body, is selected
  before the planner would be alerted.
knowledge: data/partial_model_kb
method: sfxeh
plan: door
beliefs:
  ultrasonics: [0.8, 0.0, 0.2]
  bw_camera: [0.0, 0.0, 1.0]          # missing data: a blank frame
  color_camera: [0.8, 0.0, 0.2]
  ir_camera: [0.8, 0.0, 0.2]          # evidence at hand from the backup
world:
  images:
    bw_camera: data/door_blank_bw.png
    color_camera: data/door_color.png
    ir_camera: data/door_dark_bw.png    # illuminator off: it sees what a b&w camera sees in dim light
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: replanned
  suspects: [bw_camera]
  tests:
    - {name: "diagnostic:bw_camera", outcome: confirmed}
  causes: [{type: sensor_malfunction, sensors: [bw_camera]}]
  recovery: {action: new_plan, removed: [bw_camera], added: [], plan: door_sonar_color}
