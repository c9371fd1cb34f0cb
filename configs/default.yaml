# seqloc default configuration. Every key is required: a config says what it means.
# Unknown keys are an error.

descriptor:
  # ldb: binary LDB codes (paper 000, ../shared/docs/descriptors.md), compared by Hamming.
  # thumbnail: the SeqSLAM thumbnail as a float vector (compared by L2 / cosine).
  method: ldb
  # Channels, each described by `method` and concatenated (paper 002's stacking):
  #   grey | green | ii:<alpha> (illumination invariant, paper 000 eq. 1, e.g. ii:0.48)
  #   | ii:wl=<lambda_R>,<lambda_G>,<lambda_B> (alpha from peak wavelengths, eq. 3)
  #   | log:<w_R>,<w_G>,<w_B> (any log-chromaticity channel); log forms take "@<gain>"
  #   (8-bit levels per log unit, default 64).
  channels: [grey]
  # Which of LDB's 1386 bits: even256 (256 evenly spaced bits, the default), full (all
  # 1386), or a selection file written by `seqloc learn-bits` (path relative to this file).
  ldb_bits: even256
  # Frames per place descriptor (paper 002's grouping): 1 = every frame on its own.
  group: 1
