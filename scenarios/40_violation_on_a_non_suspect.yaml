name: Missing colour data while the b&w image is dark; the violation on the b&w camera is a finding, not the cause
description: >
  The colour camera reports total ignorance (missing data): it alone is the suspect.  Its
  pre-condition, light intensity, is challenged on every camera of the plan, and the challenge
  finds the b&w camera below its minimum while the colour image is bright enough.  A violation
  explains only the suspects it implicates: for the colour camera the hypothesis is denied, and
  the b&w camera's violation is recorded as a finding.  The colour camera's own diagnostic
  finds nothing, so classification returns to step 1: the ultrasonics and the b&w camera become
  suspects and their diagnostics run.  The b&w camera's body took no part in the failure (its
  belief is confident), so the finding is not its cause there either: a finding may become a
  cause only on a body step 1's own rule suspects (for missing data, the failed body).  No cause
  explains the colour camera's missing data: an errant expectation is assumed and the planner
  is told of the finding, under both methods.
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [1.0, 0.0, 0.0]
  bw_camera: [1.0, 0.0, 0.0]
  color_camera: [0.0, 0.0, 1.0]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: planner_alerted
  suspects: [color_camera, ultrasonics, bw_camera]
  tests:
    - {name: "challenge:light_intensity", outcome: denied, implicated: [], found: [bw_camera]}
    - {name: "diagnostic:color_camera", outcome: denied}
    - {name: "diagnostic:ultrasonics", outcome: denied}
    - {name: "diagnostic:bw_camera", outcome: denied}
  causes: [{type: errant_expectation}]
  findings: [{type: environmental_change, sensor: bw_camera, precondition: light_intensity}]
