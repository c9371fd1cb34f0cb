# seqloc default configuration: the speed model (speeds 1/4 .. 4 in the path's state,
# candidates traced back 32 queries, the off-map decision; docs/graph-search.md). Every key
# is required: a config says what it means. Unknown keys are an error. Measured (Nordland
# winter vs summer, LDB 256): 0.982 at speed 1, 0.958 - 0.979 at speeds 0.5 - 3; on a map of
# summer 1-1200, 97.3% of the queries on it right and 97.1% of those beyond it "no match";
# Corridor 0.883; the synthetic matrix of `seqloc synth matrix` 1993 / 1987 / 1990 of 2000
# (seeds 1 / 2 / 3).
# configs/constant-speed.yaml is paper 001's constant-speed model (the default before).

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
  # `normalisation_window` frames. 16 (configs/constant-speed.yaml: 10): with the speed model a
  # window of 10 let look-alike stretches of the Corridor win (0.80); 16 - 30 give 0.87 -
  # 0.88 there (exact search 0.88 - 0.89) and cost Nordland 0.2 - 0.5 points a speed.
  normalisation: local_contrast
  normalisation_window: 16
  # Local contrast divides by max(window spread, contrast_floor * background spread), so a
  # frame among far worse neighbours (a tunnel's edge) does not look like a strong match.
  contrast_floor: 1.0
  # true: the frame left out of its own window's mean and spread. Counted in (false,
  # SeqSLAM's contrast), a clean match never scores past -sqrt(window - 1), about -4 here.
  # Left out, the synthetic matrix's seeds 2 and 3 come back sooner, but the graph on FAB-MAP
  # costs on Nordland falls from 0.68 to 0.59 and Nordland thumbnails 0.2-0.3 points
  # (docs/graph-search.md).
  contrast_leave_one_out: false
  # Map frames, spread evenly, costed every query as its background for the contrast floor
  # (the query's costs elsewhere in the map). 0 = none.
  background_frames: 64
  # "No match" off the map, decided per query. Each path carries a recent cost (node costs
  # and transitions, relocalization edges included, over about margin_window queries). The
  # margin is how much lower (sigma units) the best path's recent cost is than that of the
  # best established path elsewhere in the map (farther than distinct_radius frames from
  # the head and its correspondences, with at least 8 queries of its own evidence). Off the
  # map every path fits noise and the best one elsewhere is about as good; on it the true
  # path is well ahead. Below off_map_margin the query is answered hidden ("no match"; the
  # search goes on as before), once the stream has had a first clear fix (a margin of
  # twice off_map_margin): before it a low margin means an ambiguous place, not an unmapped
  # one. The margin also falls when the best path's fit (its raw cost against the
  # background sample) is more than 3 spreads worse than the stream's own sure answers
  # showed (from 64 of them on; limits fixed in code, graph/speed_model.hpp): a path far
  # ahead on the map is hidden a few queries after the drive leaves it (the synthetic
  # matrix: 196 of 200 off-map queries; Nordland's weak fit never crosses the limit). A fit
  # that changes on the map is learned anew after margin_window queries of the path margin
  # disagreeing. 0 = never. Measured on Nordland (map of summer 1-1200, whole winter
  # drive): 5 answers 97.3% of the off-map queries "no match" and keeps 97.3% of the
  # on-map ones right.
  distinct_radius: 20
  margin_window: 100
  off_map_margin: 5.0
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
  speeds: [1/4, 1/3, 1/2, 2/3, 4/5, 1, 5/4, 3/2, 2, 3, 4]
  # Moving to the next slower or faster speed of the list, in sigma units.
  speed_change_cost: 10.0
  # A path entering (first query, relocalization) at a speed k places from 1 in the list
  # pays k * speed_entry_cost * sigma: speed 1 is the prior (without it a look-alike frame
  # starts a path that stands still on it at speed 1/4: Corridor 0.88 -> 0.47).
  speed_entry_cost: 3.0
  # Steps around the expected step e of the path's speed: e + step_min - 1 ..
  # e + step_max - 1 frames, each charged transition_penalty * sigma * |step - e|.
  step_min: 0
  step_max: 2
  transition_penalty: 12.0
  # sigma, the spread of node costs: 0 = 1 with local_contrast, estimated online for raw
  # costs; or a fixed positive number.
  sigma: 0
  # Accumulated cost: acc = node + transition + decay * acc(parent); 1 = plain sum.
  decay: 0.98
  # Nodes within sigma * (1 / expansion_rate - 1) of the best are expanded (1 = greedy).
  expansion_rate: 0.05
  # At most this many nodes per query row; nodes within hypothesis_radius frames of a
  # better one of the same sequence count as the same hypothesis and are dropped.
  max_nodes: 256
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
  # The gate: the periodic candidates only while the last answer's confidence is under this
  # (0 = the fixed schedule above; being lost or starting asks the index whatever it says),
  # after a "no match", or when the best path's evidence broke off (its node costs rise a
  # sigma two queries in a row, or its raw costs no longer stand out from the background
  # sample by 1.5 spreads; so off_map_margin > 0 with a gate needs background_frames > 0).
  # The same accuracy and "no match" as the fixed schedule, at 0.4x the constant-speed
  # model's time on that schedule (`seqloc bench graph`), and the index asked for about 1%
  # of the queries on big maps (`seqloc bench scaling`, docs/scale.md).
  relocalization_confidence: 0.9
  # Queries back a candidate's path is traced (along its speed, each past node costed as the
  # search costed it then) and joined to the best node of the query where that is cheapest:
  # the candidate enters with a sequence's evidence, not one frame's. 0 = not traced (the
  # candidate joins the current best node).
  relocalization_trace: 32
  # true: a candidate away from the head whose raw cost fits like the stream's own sure
  # answers (within 2 spreads of their z against the background sample) enters without
  # relocalization_cost - where those answers lie beyond the map's best chance frame,
  # -sqrt(2 ln frames) spreads. Nordland's and the Corridor's matches do not (nothing
  # changes there); the synthetic matrix's do: back on the map 0 / 2 / 1 queries after its
  # detour instead of 2 / 6 / 6, 1993 / 1987 / 1990 of 2000 right instead of 1991 / 1983 / 1985.
  standout_entry: true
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

