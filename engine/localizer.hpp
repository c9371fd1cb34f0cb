#pragma once
// The Localizer (the KISS-ICP shape): built from one map and one config, one call per
// query frame, a small result value back. It composes features (describing the query),
// maps (the reference sequences and their correspondences), the candidate search used for
// relocalization, and the graph search.
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "engine/localizer_config.hpp"
#include "features/describer.hpp"
#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "hashing/candidate_index.hpp"
#include "maps/map.hpp"

namespace seqloc {

// The search's view of a map: its own table of sequences and M(j, t), read in place (the
// map must outlive the layout, as it must outlive the Localizer, whose costs read its
// descriptors).
class MapLayout : public ReferenceLayout {
 public:
  explicit MapLayout(const Map& map) : ReferenceLayout(map.links()) {}
};

// What the Localizer says about one query frame.
struct LocalizeResult {
  std::size_t query = 0;
  bool matched = false;  // a real node: (sequence, frame) is the place
  FrameRef match;        // head of the best path (also set when hidden)
  float cost = 0;        // node cost of the head
  float confidence = 0;  // in [0, 1]: how sure the answer (match or "no match") is right
  bool lost = false;
  bool relocalized = false;
  bool candidates_searched = false;  // the candidate index was asked for this query
  std::size_t evaluations = 0;            // all cost evaluations for this query ...
  std::size_t candidate_evaluations = 0;  // ... of which the candidate index's search
  // The candidate index was asked but could not answer (a cluster failing over): the
  // query went on without candidates.
  bool index_unavailable = false;
};

class Localizer {
 public:
  // Against a map's descriptors. The map must outlive the Localizer; the config's
  // descriptor must be the map's (checked: the message says which field differs).
  Localizer(const Map& map, LocalizerConfig config);
  // Against a precomputed cost matrix (rows = queries, one reference sequence).
  Localizer(MatrixCosts matrix, LocalizerConfig config);
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  // One query image (colour or grey, any size).
  LocalizeResult localize(const cv::Mat& image);
  // One query descriptor: row `row` of `descriptors` (kind and size of the map's).
  LocalizeResult localize(const DescriptorMatrix& descriptors, std::size_t row);
  // Matrix mode: the next row of the cost matrix.
  LocalizeResult localize_next_row();

  // Final-path entries that can no longer change, since the last call.
  std::vector<PathEntry> take_final_path();
  // End of the stream: the rest of the final path.
  std::vector<PathEntry> finish();
  // Forget the stream: the next query is query 0 of a new search (no hypotheses, no
  // history, no committed path); the map, the candidate index and the config are kept.
  void reset();

  const LocalizerConfig& config() const { return config_; }
  const ReferenceLayout& layout() const { return *layout_; }
  std::size_t queries() const { return search_->queries(); }
  // The search's k best hypotheses after the last query, best first (the answer first).
  void ranked(std::size_t k, std::vector<Hypothesis>& out) const { search_->ranked(k, out); }
  // The candidate index in use, by its own name ("auto -> ..." says what auto chose).
  std::string candidate_index_name() const { return index_->name(); }
  // Queries whose candidate search found the index unavailable, so far.
  std::size_t index_unavailable() const { return index_unavailable_; }
  std::size_t matrix_rows() const { return matrix_ ? matrix_->rows() : 0; }
  // Frames the search made nodes of for the last query (for pictures of the explored
  // graph); recorded only after record_explored(true).
  void record_explored(bool on) { record_explored_ = on; }
  const std::vector<FrameRef>& last_explored() const { return explored_; }
  // The costs of the last query against any map frame (for pictures of the cost matrix).
  const QueryCosts& last_costs() const;

 private:
  LocalizeResult run(const QueryCosts& costs, const DescriptorMatrix* query, std::size_t row);

  LocalizerConfig config_;
  std::unique_ptr<ReferenceLayout> layout_;
  std::unique_ptr<Describer> describer_;
  std::unique_ptr<DescriptorCosts> descriptor_costs_;
  std::unique_ptr<MatrixCosts> matrix_;
  std::unique_ptr<QueryHistory> history_;  // the last queries, for relocalization candidates
  std::unique_ptr<CandidateIndex> index_;
  std::unique_ptr<LazySearch> search_;
  DescriptorMatrix scratch_;
  std::vector<FrameRef> explored_;
  bool record_explored_ = false;
  bool external_ = false;
  std::size_t index_unavailable_ = 0;
};

}  // namespace seqloc
