name: From data, video noise on the colour camcorder - its diagnostic measures the noise
description: >
  Gaussian noise of 30 gray levels on the newest colour frame (camera:video_noise) breaks up
  the red extinguisher; the camera diagnostic's noise estimate (Immerkaer's operator) is far
  above any healthy frame's.
knowledge: hallway_door
plan: door
world:
  images:
    bw_camera: [../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_1.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_bw_camera_2.jpg]
    color_camera: [../knowledge/hallway_door/worlds/data/base_hallway_color_camera_0.jpg, ../knowledge/hallway_door/worlds/data/base_hallway_color_camera_1.jpg, data/faulted_noisy_color_2.png]
  ranges: {ultrasonics: ../knowledge/hallway_door/worlds/data/base_hallway_ring.csv}
expect:
  status: recovered
  causes: [{type: sensor_malfunction, sensors: [color_camera]}]
  recovery: {action: prune, removed: [color_camera]}
