# Paper 001's constant-speed model, seqloc's default before the speed model (issue 11):
# query and map frames taken at the same spacing, no off-map decision, candidates not
# traced. Nordland winter vs summer, LDB 256: 0.974 at speed 1, but 0.000 at speed 2 and
# 11 of 588 off-map queries "no match" (configs/default.yaml follows those). Kept as the
# baseline of `seqloc bench graph` and for streams known to run at the map's spacing.
# Keys as in configs/default.yaml; every key is required, unknown keys are errors.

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

map:
  # Correspondences M(j, t) between a map's sequences from positions (build-map and map add
  # with --correspondences positions, the default): each frame is paired with the nearest
  # frame of every other sequence if that one lies within this many metres, and vice versa.
  # Metres in the map's local frame: x/y as the pose files give them, or lat/lon projected
  # about the map's first position (maps/positions.hpp).
  correspondence_radius_m: 25

localizer:
  # The graph search (paper 001) and what the measurements on weak descriptors showed it
  # needs (docs/graph-search.md). Defaults measured on Nordland winter vs summer, LDB 256.
  #
  # Node costs: `none` uses the raw cost (Hamming bits, L2...), `local_contrast` the
  # SeqSLAM local contrast of the cost along the reference axis, (c - mean) / std over
  # `normalisation_window` frames (helps on Nordland, hurts on the Corridor: measure).
  normalisation: local_contrast
  normalisation_window: 10
  # Local contrast divides by max(window spread, contrast_floor * background spread), so a
  # frame among far worse neighbours (a tunnel's edge) does not look like a strong match.
  contrast_floor: 0.0
  # The frame counted in its own window's mean and spread (SeqSLAM's contrast).
  contrast_leave_one_out: false
  # Map frames, spread evenly, costed every query as its background for the contrast floor
  # (the query's costs elsewhere in the map). 0 = none.
  background_frames: 0
  # "No match" off the map, decided per query. Each path carries a recent cost (node costs
  # and transitions, relocalization edges included, over about margin_window queries). The
  # margin is how much lower (sigma units) the best path's recent cost is than that of the
  # best established path elsewhere in the map (farther than distinct_radius frames from the head and its
  # correspondences, not born of a relocalization candidate in the last 8 queries). Off the
  # map every path fits noise and the best one elsewhere is about as good; on it the true
  # path is well ahead. Below off_map_margin the query is answered hidden ("no match"; the
  # search goes on as before). 0 = never. Measured on Nordland (map of summer 1-1200, whole
  # winter drive): 4 answers 94% of the off-map queries "no match" and keeps 93% of the
  # on-map ones right (0: 1.5% and 96%); at speed 1 on the whole map 0.953 instead of 0.974.
  # (With off_map_margin > 0 and relocalization_confidence > 0, background_frames must be > 0.)
  distinct_radius: 20
  margin_window: 64
  off_map_margin: 0.0
  # confidence = 1 / (1 + exp(-confidence_slope * (margin - confidence_center))) that the
  # query is on the map: for a real answer that it is right, for a hidden one 1 minus that.
  confidence_center: 4.0
  confidence_slope: 1.0
  # Non-match cost m, in node-cost units: a node costlier than m is hidden ("no match")
  # and enters the path with the constant m.
  non_match_cost: 1.5
  # Speeds the path may hold, in map frames per query, ascending, 1 among them: a path's
  # state is (frame, speed a/b, phase), and at speed a/b it advances a frames in b
  # queries at no transition cost (1/2 steps 0, 1, 0, 1; 3/2 steps 1, 2, 1, 2). The query
  # may run at any speed in this range and change it within a drive. [1] alone is the
  # constant-speed model (query and map frames taken at the same spacing).
  speeds: [1]
  # Moving to the next slower or faster speed of the list, in sigma units.
  speed_change_cost: 10.0
  # A path entering (first query, relocalization) at a speed k places from 1 in the list
  # pays k * speed_entry_cost * sigma: speed 1 is the prior (configs/default.yaml; without
  # it a look-alike frame starts a path that stands still on it at speed 1/4).
  speed_entry_cost: 3.0
  # Steps around the expected step e of the path's speed: e + step_min - 1 ..
  # e + step_max - 1 frames, each charged transition_penalty * sigma * |step - e|.
  step_min: 0
  step_max: 2
  transition_penalty: 6.0
  # sigma, the spread of node costs: 0 = 1 with local_contrast, estimated online for raw
  # costs; or a fixed positive number.
  sigma: 0
  # Accumulated cost: acc = node + transition + decay * acc(parent); 1 = plain sum.
  decay: 0.98
  # Nodes within sigma * (1 / expansion_rate - 1) of the best are expanded (1 = greedy).
  expansion_rate: 0.05
  # At most this many nodes per query row; nodes within hypothesis_radius frames of a
  # better one of the same sequence count as the same hypothesis and are dropped.
  max_nodes: 32
  hypothesis_radius: 0
  # Extra cost (sigma units) of moving to another sequence through a correspondence.
  switch_cost: 0.0
  # Lost when more than lost_fraction of the last lost_window path nodes are hidden.
  lost_window: 5
  lost_fraction: 0.8
  # Relocalization: this many candidates from the candidate index, linked to the current
  # best node beside the current paths, when lost and also every relocalization_interval
  # queries (0 = only when lost); at relocalization_cost (sigma units) while the best path
  # is not lost, at no extra cost while it is.
  relocalization_candidates: 10
  relocalization_cost: 12.0
  relocalization_interval: 2
  # Those periodic candidates only while the last answer's confidence is below this
  # (0 = the fixed schedule above; being lost or starting asks the index whatever it says).
  # 0.9 keeps the accuracy of the fixed schedule on Nordland, Corridor and the synthetic
  # worlds while asking the index for 1-2% of the queries instead of half of them (the time
  # targets of big float maps, `seqloc bench scaling`, docs/scale.md). With off_map_margin
  # > 0 it also asks after every "no match" and while the best path's raw costs stand out
  # from the background sample by less than 1.5 spreads, so it needs background_frames > 0
  # (refused otherwise): "no match" needs the paths elsewhere that the candidates seed
  # (without that trigger 0.971 -> 0.000 of off-map queries hidden with a contrast window of
  # 10; configs/default.yaml).
  relocalization_confidence: 0.9
  # Queries back a candidate's path is traced (along its speed, each past node costed as the
  # search costed it then) and joined to the best node of the query where that is cheapest:
  # the candidate enters with a sequence's evidence, not one frame's. 0 = not traced (the
  # candidate joins the current best node). configs/default.yaml uses 32.
  relocalization_trace: 0
  # true: a candidate whose raw cost fits like the stream's own sure answers enters
  # without relocalization_cost, where those lie beyond the map's best chance frame.
  standout_entry: false
  # Candidate index (hashing/factory.cpp), a FAISS-style string: auto (chosen by the map:
  # exact for small maps, LSH for binary maps over 20k frames, kd-trees for float maps over
  # 2^24 floats; hashing/auto_index.hpp; `seqloc localize` prints the choice); exact (every frame);
  # lsh:tables=6,key=12,probe=1 (multi-probe LSH, binary codes; key ~ log2(frames) - 4);
  # kdtree:trees=4,checks=256 (randomized kd-trees, float descriptors);
  # faiss:HNSW32,ef=64 / faiss:IVF1024,Flat,nprobe=16 / faiss:RR256,HNSW32,rerank=4 (FAISS
  # index_factory strings, float descriptors, re-ranked exactly; hashing/faiss_index.hpp);
  # redis:nodes=HOST:PORT+HOST:PORT,... (the LSH tables in a Redis Cluster, published by
  # `seqloc map publish`; README "Redis"). Seeded: the same
  # map and string give the same candidates in every run. Hashed indices build on load.
  candidate_index: auto
  # Rows kept before the oldest answer is made final even if hypotheses disagree.
  max_lag: 500
  # Cost of float descriptors: l2, cosine or l1.
  float_metric: l2

