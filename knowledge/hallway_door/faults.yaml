# The fault model of fault-injection campaigns (sfxeh campaign; knowledge/README.md, faults.yaml):
# what can go wrong with Clementine's sensors, injected into the real photographs and Killian
# sonar scans of the data scenarios.  The handler never reads this file.
max_faults: 2          # at most two simultaneous faults in one case
extra: 0.35            # after the first fault, each further one with this chance (up to max_faults)

# Base worlds: healthy scenarios, the percept's true value in each.  A path is relative to this
# file, or the name of a scenario shipped with sfxeh.
bases:
  - scenario: 20_data_lights_on.yaml     # the hallway door, lights on: every extractor sees it
    truth: present
    weight: 3
  - scenario: 23_data_no_door.yaml       # a corridor of lockers: no door (an errant expectation)
    truth: absent

# Each fault: the ground-truth cause it stands for, its rate (the share of cases whose first
# fault is this one; the rates sum to 1), and the injector that transforms the world data of
# its sensors, with the parameters drawn for it per case.
faults:
  - id: healthy
    cause: none                           # a healthy control: nothing injected
    rate: 0.15

  - id: dim_lights                        # the paper's demonstration (section 4.2)
    cause: environmental_change
    precondition: light_intensity
    sensors: [bw_camera, color_camera]    # the lights dim for both cameras...
    implicates: [bw_camera]               # ...the camcorder's auto-gain keeps its mean above 100
    rate: 0.15
    injector: camera:dim_lights
    params:
      compressions: {integer: [2, 6]}     # the paper's two histogram compressions, or more
      factor: {uniform: [0.7, 0.8]}
      auto_gain: [color_camera]

  - id: lights_off                        # so dark that the camcorder's auto-gain tops out too
    cause: environmental_change
    precondition: light_intensity         # both cameras below their minimum mean (100, 110)
    rate: 0.05
    injector: camera:dim_lights
    params:
      compressions: {integer: [9, 12]}    # 0.75 ** 9 to 0.75 ** 12 of the light
      factor: 0.75
      auto_gain: [color_camera]

  - id: bw_blank                          # a dead b&w camera or a cut video line
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.1
    injector: camera:blank_frame
    params: {level: {integer: [0, 12]}}

  - id: color_blank
    cause: sensor_malfunction
    sensor: color_camera
    rate: 0.05
    injector: camera:blank_frame
    params: {level: {integer: [0, 12]}}

  - id: bw_frozen                         # the frame grabber returns the same buffer again
    cause: sensor_malfunction
    sensor: bw_camera
    rate: 0.05
    injector: camera:freeze
    params: {frames: {integer: [1, 3]}}

  - id: stuck_transducer                  # one transducer's echo timer stopped updating
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.15
    injector: ultrasonics:stuck_transducer
    params: {transducer: {integer: [0, 23]}}

  - id: dead_arc                          # a run of transducers hear no echo
    cause: sensor_malfunction
    sensor_type: sonar
    rate: 0.1
    injector: ultrasonics:dead_transducers
    params:
      first: {integer: [0, 23]}
      count: {integer: [1, 12]}

  - id: noisy_ranges                      # crosstalk, a loose connector
    cause: sensor_malfunction
    sensor: ultrasonics
    rate: 0.1
    injector: ultrasonics:noisy_ranges
    params:
      sigma: {uniform: [0.05, 1.0]}
      seed: {integer: [0, 1000000]}

  - id: sonar_selftest                    # the ring's on-board self-test reports an error
    cause: sensor_malfunction
    sensor: ultrasonics
    rate: 0.1
    injector: ultrasonics:fail_selftest

# Faults that touch a common sensor are never injected together (the ground truth would be
# ambiguous) unless listed here; faults listed under exclusive never are.
together:
  - [stuck_transducer, sonar_selftest]
  - [dead_arc, sonar_selftest]
exclusive: []
