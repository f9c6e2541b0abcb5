# As knowledge/hallway_door's sonar_echo: the laser is used actively to tell "no surface in the
# beam" from "a surface that does not echo", so it must pass its own diagnostic first.
preconditions:
  - id: sonar_echo
    attribute: echoes from the surfaces the laser sees in each transducer's beam
    expected:
      sonar_left: {max_silent: 1, span: [-0.5, 89.5]}
      sonar_right: {max_silent: 1, span: [-90.5, -0.5]}
    challenge: ultrasonics:echo_challenge
    uses: [laser]
    params: {max_range: 10.0, laser_span: [-90.5, 89.5], surface_within: 9.0}
