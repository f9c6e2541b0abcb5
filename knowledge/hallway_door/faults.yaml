# The fault model of fault-injection campaigns (sfxeh campaign; knowledge/README.md, faults.yaml):
# what can go wrong with Clementine's sensors, injected as their drivers would report it into
# six healthy worlds made from public photographs and Killian Court scans (worlds/make_worlds.py).
# It was written before any diagnostic was tuned to it.  worlds/faults_heldout.yaml holds the same
# kinds of fault over three other worlds, with wider parameters, and no diagnostic was tuned on
# it.  The injectors' parameters and defaults: docs/reference/knowledge-base.md, "The shipped injectors".  The
# handler never reads this file.
max_faults: 2          # at most two simultaneous faults in one case
extra: 0.3             # after the first fault, each further one with this chance (up to max_faults)

# Base worlds: healthy scenarios (three frames per camera, six ring scans), the percept's true
# value in each.  Door views beside a corner of the corridor; no-door views in straight stretches
# (where the b&w camera sees verticals anyway, the healthy world fails and the planner is
# rightly alerted).
bases:
  - {scenario: worlds/base_hallway.yaml, truth: present, weight: 2}
  - {scenario: worlds/base_astronaut.yaml, truth: present, weight: 2}
  - {scenario: worlds/base_cameraman.yaml, truth: present, weight: 2}
  - {scenario: worlds/base_lockers.yaml, truth: absent}
  - {scenario: worlds/base_gravel.yaml, truth: absent}
  - {scenario: worlds/base_brick.yaml, truth: absent}

# Each fault: the ground-truth cause it stands for, its rate (the share of cases whose first
# fault is this one; the rates sum to 1), and the injector that transforms the world data of
# its sensors, with the parameters drawn for it per case.  frames / scans: how many of the
# newest frames or scans the fault reaches (the history before it is as the sensor sent it).
faults:
  - id: healthy
    cause: none                           # a healthy control: nothing injected
    rate: 0.10

  # -- the light, for both cameras -------------------------------------------------------------
  - id: dim_lights                        # the paper's demonstration (section 4.2)
    cause: environmental_change
    precondition: light_intensity
    sensors: [bw_camera, color_camera]
    implicates: [bw_camera]               # the camcorder's auto-gain keeps its mean above 100
    rate: 0.08
    injector: camera:dim_lights
    params:
      compressions: {integer: [2, 4]}
      factor: {uniform: [0.7, 0.8]}
      auto_gain: [color_camera]
      noise: 2.0                          # the sensors' own read noise stays in the dark
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 3]}

  - id: dim_lights_manual_gain            # the same with the camcorder's auto-gain off
    cause: environmental_change
    precondition: light_intensity
    sensors: [bw_camera, color_camera]    # both fall below their minimum mean
    rate: 0.05
    injector: camera:dim_lights
    params:
      compressions: {integer: [2, 4]}
      factor: {uniform: [0.7, 0.8]}
      noise: 2.0
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 3]}

  - id: lights_off                        # so dark that the camcorder's auto-gain tops out too
    cause: environmental_change
    precondition: light_intensity
    sensors: [bw_camera, color_camera]
    rate: 0.06
    injector: camera:dim_lights
    params:
      compressions: {integer: [9, 14]}    # 0.75 ** 9 to 0.75 ** 14 of the light
      factor: 0.75
      auto_gain: [color_camera]
      noise: {uniform: [1.0, 3.0]}
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 3]}

  # -- one camera ---------------------------------------------------------------------------------
  - id: bw_blank                          # a dead b&w camera or a cut video line: exact constants
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.06
    injector: camera:blank_frame
    params: {level: {integer: [0, 12]}}

  - id: color_blank
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.04
    injector: camera:blank_frame
    params: {level: {integer: [0, 12]}}

  - id: bw_frozen                         # the frame grabber returns the same buffer again
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.04
    injector: camera:freeze
    params: {frames: {integer: [1, 3]}}

  - id: color_frozen
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.03
    injector: camera:freeze
    params: {frames: {integer: [1, 3]}}

  - id: bw_blur                           # the lens defocused or fogged
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.05
    injector: camera:blur
    params:
      sigma: {uniform: [2.5, 8.0]}
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 2]}

  - id: color_blur
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.03
    injector: camera:blur
    params:
      sigma: {uniform: [2.5, 8.0]}
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 2]}

  - id: bw_video_noise                    # a failing sensor, interference on the video line
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.05
    injector: camera:video_noise
    params:
      sigma: {uniform: [15.0, 50.0]}
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 3]}

  - id: color_video_noise
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.03
    injector: camera:video_noise
    params:
      sigma: {uniform: [15.0, 50.0]}
      seed: {integer: [0, 1000000]}
      frames: {integer: [1, 3]}

  - id: color_cast                        # white balance gone wrong, a weak chroma channel
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.04
    injector: camera:colour_cast
    params:
      channel: {choice: [0, 1, 2]}
      gain: {uniform: [0.1, 0.5]}
      frames: {integer: [1, 2]}

  - id: bw_partial_blackout               # part of the sensor's readout dead
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.04
    injector: camera:partial_blackout
    params:
      fraction: {uniform: [0.3, 0.7]}
      side: {choice: [top, bottom, left, right]}
      level: {integer: [0, 8]}
      frames: {integer: [1, 3]}

  - id: color_partial_blackout
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.03
    injector: camera:partial_blackout
    params:
      fraction: {uniform: [0.3, 0.7]}
      side: {choice: [top, bottom, left, right]}
      level: {integer: [0, 8]}
      frames: {integer: [1, 3]}

  - id: bw_flicker                        # a failing iris or gain control: brightness jumps
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.03
    injector: camera:flicker
    params:
      amplitude: {uniform: [0.3, 0.6]}
      frames: {integer: [2, 3]}

  # -- the sonar ring -------------------------------------------------------------------------------
  - id: stuck_transducer                  # one transducer's echo timer stopped updating
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.05
    injector: ultrasonics:stuck_transducer
    params: {transducer: {integer: [0, 23]}}

  - id: dead_arc                          # a run of transducers hear nothing
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.06
    injector: ultrasonics:dead_transducers
    params:
      first: {integer: [0, 23]}
      count: {integer: [1, 12]}
      reading: {choice: [max, zero]}      # the firmware's "no echo", a driver's "no measurement"
      scans: {integer: [1, 6]}

  - id: dropouts                          # transducers that miss pings now and then
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.04
    injector: ultrasonics:dropouts
    params:
      first: {integer: [0, 23]}
      count: {integer: [1, 4]}
      rate: {uniform: [0.3, 0.8]}
      seed: {integer: [0, 1000000]}

  - id: noisy_ranges_weak                 # crosstalk
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.03
    injector: ultrasonics:noisy_ranges
    params:
      sigma: {uniform: [0.05, 0.2]}
      seed: {integer: [0, 1000000]}

  - id: noisy_ranges_strong               # a loose connector
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.04
    injector: ultrasonics:noisy_ranges
    params:
      sigma: {uniform: [0.3, 1.5]}
      seed: {integer: [0, 1000000]}

  - id: sonar_selftest                    # the ring's on-board self-test reports an error
    cause: sensor_malfunction
    sensor: ultrasonics
    rate: 0.02
    injector: ultrasonics:fail_selftest

# Faults that touch a common sensor are never injected together (the ground truth would be
# ambiguous) unless listed here; faults listed under exclusive never are.
together:
  - [stuck_transducer, sonar_selftest]
  - [dead_arc, sonar_selftest]
exclusive: []
