# Environmental pre-conditions: what the environment must be for a sensor to perform acceptably.
preconditions:
  - id: light_intensity
    attribute: mean pixel value of the camera image
    # Minimum mean pixel value per camera (section 4.2, Figure 5b: "thresholds bandw: 110 color: 100").
    expected:
      bw_camera: {min: 110}
      color_camera: {min: 100}
    challenge: camera:intensity_challenge
    display: {name: intensity}   # Figure 5b: "Check intensity", "returnval for intensity is: 0x2"
    uses: []            # reads the images that led to the failure; no other sensor is used actively
    params: {auto_gain: [color_camera]}  # hides a dimming from its mean; the b&w camera has none
  # The sonar arcs hear an echo only from surfaces that send the ping back: a smooth wall met at a
  # grazing angle reflects it away (specular reflection), a sound-absorbing one swallows it, and
  # the transducer reads its maximum range as if the way were open.  The laser's beam is
  # scattered back by the same surfaces, so the challenge uses it actively to tell "no surface
  # there" from "a surface that does not echo"; its diagnostic runs first (a soiled or dead laser
  # would vouch for surfaces it cannot see).  The whole ring (plan door) would depend on this too;
  # it is left out so that the paper's plan keeps the paper's one pre-condition and test list.
  - id: sonar_echo
    attribute: echoes from the surfaces the laser sees in each transducer's beam
    expected:             # span: the bearings the arc covers (as its extractor's), degrees
      sonar_left: {max_silent: 1, span: [-0.5, 89.5]}
      sonar_right: {max_silent: 1, span: [-90.5, -0.5]}
    challenge: ultrasonics:echo_challenge
    uses: [laser]
    params: {max_range: 10.0, laser_span: [-90.5, 89.5], surface_within: 9.0}
