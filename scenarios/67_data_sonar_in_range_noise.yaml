name: From data, noise on every sonar reading - disagreement over time and round the ring
description: >
  Gaussian noise of 0.8 m on every reading with an echo (ultrasonics:noisy_ranges): every
  reading stays in range, so no range test can see it; the readings disagree with each
  transducer's own previous ones and with their neighbours', which the diagnostic measures.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_2.jpg]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_2.jpg]
  ranges: {ultrasonics: data/faulted_ring_noisy.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: prune, removed: [ultrasonics]}
