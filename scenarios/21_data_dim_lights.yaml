name: From data alone, dim lights - the b&w camera loses the edges, the camcorder's auto-gain keeps the red
description: >
  The paper's demonstration computed end to end: the extractors turn the dimmed images into the
  conflict of Figure 5, the light-intensity challenge confirms the environmental change, the b&w
  camera is pruned and the door is found.
knowledge: hallway_door
plan: door
world:
  images: {bw_camera: data/hallway_dark_bw.png, color_camera: data/hallway_dark_color.png}
  ranges: {ultrasonics: data/ring_corner.csv}
expect:
  status: recovered
  beliefs:
    bw_camera: {source: extracted, belief: [0.0, 0.8, 0.2]}
    color_camera: {source: extracted, belief: [0.9, 0.0, 0.1]}
  failure: {step: fusion, errors: [{kind: high_conflict}]}
  causes: [{type: environmental_change, sensors: [bw_camera], precondition: light_intensity}]
  recovery: {action: prune, removed: [bw_camera]}
  fused: {support: 0.99}
