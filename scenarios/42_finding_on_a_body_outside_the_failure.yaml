name: The ultrasonics' high uncertainty while the b&w image is dark; the b&w violation is a finding, never the cause
description: >
  The ultrasonics report high uncertainty: by step 1's rule for that failure kind the failed body
  alone is the suspect.  Its diagnostic finds nothing, so classification returns to step 1 and
  the cameras become suspects; the light intensity challenge then finds the b&w image below its
  minimum.  The b&w camera's belief is confident and took no part in the failure, so the
  violation does not explain it (step 2 generates hypotheses "explaining the failure"): it is a
  finding for the planner, not a cause.  No cause explains the ultrasonics' uncertainty: an
  errant expectation is assumed and the planner is told of the finding.  The b&w camera is not
  pruned (pruning it would leave the same failure, and a second round would take the same
  finding for its cause).
knowledge: hallway_door
plan: door
beliefs:
  ultrasonics: [0.1, 0.1, 0.8]        # high uncertainty
  bw_camera: [0.9, 0.0, 0.1]          # confident, although its image is dark
  color_camera: [0.9, 0.0, 0.1]
world:
  images: {bw_camera: data/door_dark_bw.png, color_camera: data/door_color.png}
  ranges: {ultrasonics: data/ring.csv}
expect:
  status: planner_alerted
  suspects: [ultrasonics, bw_camera, color_camera]
  tests:
    - {name: "diagnostic:ultrasonics", outcome: denied}
    - {name: "challenge:light_intensity", outcome: denied, implicated: [], found: [bw_camera]}
    - {name: "diagnostic:bw_camera", outcome: denied}
    - {name: "diagnostic:color_camera", outcome: denied}
  causes: [{type: errant_expectation}]
  findings: [{type: environmental_change, sensor: bw_camera, precondition: light_intensity}]
  recovery: {action: alert_planner, removed: [], added: []}
  rounds: []
