# FAB-MAP 2.0 on paper 002's colour-constant stack: the grey channel plus two
# log-chromaticity channels, each with its own detector threshold and vocabulary; the
# stacked bags train the Chow-Liu tree. Keys as in configs/fabmap.yaml (documented there).
# Needs colour images: on grey images (Nordland) the colour channels are flat and training
# stops with "no keypoints".
fabmap:
  features:
    type: kaze
    upscale: 2.0
    max_features: 300
  channels:
    - {channel: grey, threshold: 0.0005, words: 1000}
    - {channel: "ii:0.48", threshold: 0.0005, words: 300}
    - {channel: "log:1,-0.5,-0.5", threshold: 0.0005, words: 300}
  vocabulary:
    lookup: exact
    iterations: 10
    max_descriptors: 100000
    seed: 1
  tree:
    candidates: 64
    smoothing: 1.0
  detector:
    p_z_given_e: 0.39
    p_z_given_not_e: 0.0
  new_place:
    samples: 500
    seed: 1
    prior: 0.9
  grouping:
    size: 1
    min_count: 1
  motion:
    enabled: false
    window: 2
    uniform: 0.1
