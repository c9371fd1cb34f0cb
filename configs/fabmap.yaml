# FAB-MAP 2.0 baseline (issue 7, paper 002): `seqloc fabmap train / eval`. Its own file
# because the localizer config loader refuses unknown top-level sections. Every key is
# required; unknown keys are an error.
fabmap:
  features:
    # Local features: kaze (64 floats, k-means vocabulary), akaze (KAZE descriptor, floats)
    # or orb (256 bits, k-majority vocabulary). No SURF in this OpenCV build.
    type: kaze
    # The image is scaled by this factor before detection (Nordland is 64x32).
    upscale: 2.0
    # The strongest keypoints kept per image and channel (0 = all).
    max_features: 300
  # Channels, each with its own detector threshold and vocabulary (paper 002's stack:
  # grey plus colour-constant channels, e.g. {channel: "ii:0.48", threshold: ..., words: ...}).
  # Channel names as in the descriptor section (grey, green, ii:<alpha>, log:<w_R>,<w_G>,<w_B>).
  # threshold: KAZE / AKAZE response threshold, or ORB's FAST threshold (whole number).
  channels:
    - {channel: grey, threshold: 0.0005, words: 1000}
  vocabulary:
    # Word lookup: exact (brute force, exact) or kdtree (cv::flann, float features; seeded).
    lookup: exact
    iterations: 10
    # A seeded random subset of the training descriptors when there are more (0 = all).
    max_descriptors: 100000
    seed: 1
  tree:
    # The strongest mutual-information partners of each word offered to the maximum
    # spanning tree (>= words - 1: the exact Chow-Liu tree).
    candidates: 64
    # Laplace pseudo-count of the tree's probabilities.
    smoothing: 1.0
  detector:
    # p(z = 1 | e = 1) and p(z = 1 | e = 0): FAB-MAP's detector model.
    p_z_given_e: 0.39
    p_z_given_not_e: 0.0
  new_place:
    # Training bags used as samples of the new place (0 = all), chosen with the seed.
    samples: 500
    seed: 1
    # p(new place) before the observation; the map's places share the rest equally.
    prior: 0.9
  grouping:
    # Frames per place (paper 002: 5); a word is present when seen at least min_count
    # times over the group (paper 002: 2). size 1, min_count 1 = every frame on its own.
    size: 1
    min_count: 1
  motion:
    # FAB-MAP's simple motion model: the last query's place posterior, moved forward by up
    # to `window` places, mixed with `uniform` of an even spread, is the next prior. Off:
    # every query on its own (the single-image baseline beside fi).
    enabled: false
    window: 2
    uniform: 0.1
