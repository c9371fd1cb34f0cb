#pragma once
// FAB-MAP 2.0 in the evaluation harness (issue 7, paper 002): method `fabmap` with the
// model's channels (grey, or the colour-constant stack) and the config's grouping.
//
// Places: without grouping every map frame is a place. With grouping (config
// fabmap.grouping, size n > 1) a place is n consecutive frames of one sequence (the last
// group of a sequence may be shorter; groups never cross sequences) and the queries are
// grouped the same way, in blocks of n consecutive queries; a word is present in a grouped
// bag when seen at least min_count times over the group. Every query of a block gets its
// block's result, reported as the frame at the query's offset within the block (clipped to
// the place's frames); so a grouped run is not online: a query's answer waits for the rest
// of its block. Time per query = the block's inference time / its queries.
//
// With fabmap.motion enabled, FAB-MAP's simple motion model carries each block's posterior
// to the next as its prior (fabmap/inference.hpp motion_prior): then fabmap uses the
// sequence; off (the default) it is a single-image method like fi.
//
// Per query: the best place's frame, score = -log p(place | Z) (lower = better; the
// posterior includes "new place", so a query FAB-MAP thinks is new gets a high score), the
// k most probable places as frames (same offset rule), and the time of the inference
// (the query's words are computed beforehand, as the other methods' descriptors are;
// FabMapRunStats gives that time separately).
#include <cstddef>
#include <string>
#include <vector>

#include "engine/query_stream.hpp"
#include "eval/eval_baselines.hpp"
#include "fabmap/bags.hpp"
#include "fabmap/config.hpp"
#include "fabmap/model.hpp"
#include "graph/cost_sources.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct FabMapRunStats {
  double describe_seconds_per_image = 0;  // local features + word lookup, map and queries
  std::size_t places = 0;
  double mean_query_words = 0;    // words present per (grouped) query bag
  double mean_place_words = 0;    // words present per (grouped) place bag
  double postings_per_query = 0;  // inverted-index entries visited per query (places + samples)
};

// FAB-MAP's images come from the frame sources of engine/query_stream.hpp, as the other
// methods' do: a query drive through open_query_stream (folder, list, video, ROS bag
// topic), the map's frames through open_sequence_frames (image files, or the frames of the
// video or recording the map was built from). No method reads images by path on its own.

// The word counts of every frame of a stream, in order: frames read in batches, described
// on all cores (deterministic). Throws seqloc::Error naming `where` and the frames that
// cannot be read. `names` (optional) receives the frames' names.
std::vector<fabmap::WordCounts> fabmap_stream_words(const fabmap::FabMapModel& model,
                                                    FrameSource& frames, const std::string& where,
                                                    const fabmap::TrainProgress& progress = {},
                                                    std::vector<std::string>* names = nullptr);
// The word counts of the map's frames in map order (map_columns); throws seqloc::Error
// naming a sequence built from descriptors only.
std::vector<fabmap::WordCounts> fabmap_map_words(const fabmap::FabMapModel& model, const Map& map,
                                                 const fabmap::TrainProgress& progress = {});

// Describes the map's frames and the query frames with the model (all cores), then
// run_fabmap_words.
MethodRun run_fabmap(const Map& map, FrameSource& queries, const fabmap::FabMapModel& model,
                     const fabmap::FabMapConfig& cfg, std::size_t k = 20,
                     FabMapRunStats* stats = nullptr);

// On word counts already computed: one per map frame in map order, one per query.
MethodRun run_fabmap_words(const Map& map, const std::vector<fabmap::WordCounts>& map_words,
                           const std::vector<fabmap::WordCounts>& query_words,
                           const fabmap::FabMapModel& model, const fabmap::FabMapConfig& cfg,
                           std::size_t k = 20, FabMapRunStats* stats = nullptr);

// The graph's cost source: rows = queries, columns = map frames in map order, value =
// -log p(place of the frame | the query's (grouped) bag), row-major. With several map
// sequences the columns are all of them one after the other; MatrixCosts and the
// Localizer over MatrixCosts treat a matrix as one reference sequence, so use a
// single-sequence map for the graph.
std::vector<float> fabmap_cost_matrix(const Map& map,
                                      const std::vector<fabmap::WordCounts>& map_words,
                                      const std::vector<fabmap::WordCounts>& query_words,
                                      const fabmap::FabMapModel& model,
                                      const fabmap::FabMapConfig& cfg);
MatrixCosts fabmap_matrix_costs(const Map& map, const std::vector<fabmap::WordCounts>& map_words,
                                const std::vector<fabmap::WordCounts>& query_words,
                                const fabmap::FabMapModel& model, const fabmap::FabMapConfig& cfg);

}  // namespace seqloc
