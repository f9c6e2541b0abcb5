name: From data alone, a transducer stuck in a real Killian scan hides the corner
knowledge: hallway_door
plan: door
world:
  images: {bw_camera: data/hallway_bw.png, color_camera: data/hallway_color.png}
  ranges: {ultrasonics: data/ring_corner_stuck.csv}
expect:
  status: recovered
  beliefs:
    ultrasonics: {source: extracted, belief: [0.0, 0.8, 0.2]}
  causes: [{type: sensor_malfunction, sensors: [ultrasonics]}]
  recovery: {action: prune, removed: [ultrasonics]}
  fused: {support: 0.99}
