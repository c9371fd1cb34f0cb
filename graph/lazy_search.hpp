#pragma once
// The online search over the lazy data-association graph (paper 001; the public
// single-sequence code's weak points in shared/docs/graph-search.md are what this avoids).
//
// One call per query. Nodes of the new query row are created only as children of the
// previous row's nodes worth expanding (fan-out within a sequence E^X, through the map's
// correspondences E^m), or, when the search is lost or starting, from relocalization
// candidates (E^s at the start, E^l later: linked to the current best node, beside the
// current paths, never replacing them). Costs are asked of the cost source only for the
// nodes touched (and, with local-contrast normalisation, their window).
//
// Path cost (documented rule): a node is (sequence, frame, speed state); acc(child) =
// e(child) + min over parents of [decay * acc(parent) + penalty * sigma * |step - expected|
// (+ speed change, switch or relocalization cost)] with e = min(node cost, m): a hidden node
// (cost > m) enters with the constant m. The answer is real when the head's node is not
// hidden and the query is on the map by the margin of its path (docs/graph-search.md).
//
// Per query the work depends on the nodes kept (bounded by max_nodes), never on how long
// the stream has run: running sums replace walks over the path, and rows of nodes that no
// live hypothesis descends from are freed at once. Rows whose answer can no longer change
// are committed (take_committed()) and forgotten, so memory stays bounded on an endless
// stream; after max_lag rows a row is committed along the current best path even if
// other hypotheses still disagree about it.
#include <cstdint>
#include <deque>
#include <vector>

#include "graph/frame_table.hpp"
#include "graph/search_types.hpp"
#include "graph/speed_model.hpp"

namespace seqloc {

class LazySearch {
 public:
  // The layout must outlive the search.
  LazySearch(const ReferenceLayout& layout, SearchConfig config);

  const SearchConfig& config() const { return config_; }

  // True when the next query should be given relocalization candidates: before the first
  // node exists, and whenever the best path is lost.
  bool needs_candidates() const;
  // Off: every traced candidate is traced to its full depth, not stopped where no deeper
  // junction can win (the same answers; the tests' oracle of the bound).
  void set_trace_bound(bool on) { trace_bound_ = on; }

  // Processes the next query. `candidates` are used only when needs_candidates().
  // `history`, when given and relocalization_trace > 0, holds the costs of the queries
  // before this one: a candidate's path is then traced up to relocalization_trace queries
  // back along its speed's diagonal and joined by a relocalization edge to the best node of
  // the query where that is cheapest, so it enters with the evidence of a sequence instead
  // of one frame's.
  QueryAnswer step(const QueryCosts& costs, const std::vector<FrameRef>& candidates,
                   const QueryHistory* history = nullptr);

  // Final-path entries that can no longer change, in query order, since the last call.
  std::vector<PathEntry> take_committed();

  // Ends the stream: commits the rest of the best path; returns what take_committed()
  // would have returned plus those entries. The search can go on with the next query.
  std::vector<PathEntry> finish();

  std::size_t queries() const { return next_query_; }
  // Nodes held in memory (live rows), and the rows they span.
  std::size_t live_nodes() const;
  std::size_t live_rows() const { return rows_.size(); }
  // The frames the last step made nodes of (costed), in no particular order.
  void explored(std::vector<FrameRef>& out) const {
    out.clear();
    for (const Node& n : children_) out.push_back(n.ref);
  }
  // The newest row's k best hypotheses (every kept node is a distinct frame), best first.
  void ranked(std::size_t k, std::vector<Hypothesis>& out) const;
  // Current spread estimate (sigma) used for penalties and the expansion margin.
  float sigma() const { return sigma_; }

 private:
  static constexpr std::uint32_t kNone = 0xffffffffu;
  // Queries a relocalization candidate's path is kept beyond max_nodes (see step()).
  static constexpr std::uint8_t kCandidateGrace = 8;

  struct Node {
    FrameRef ref;
    float acc = 0;
    float cost = 0;                // e: node cost after normalisation, before the hidden clamp
    float raw = 0;                 // cost source's value
    float incoming = 0;            // best incoming edge value (decay * acc(parent) + transition)
    float trans = 0;               // its transition cost (not a relocalization edge's)
    float recent = 0;              // recent cost of the path ending here (on-map margin)
    std::uint32_t parent = kNone;  // index in the previous row
    std::uint32_t refs = 0;        // live children + 1 while in the newest row
    std::uint32_t hist = 0;        // hidden flags of the last path nodes, bit 0 = this
    std::uint8_t hist_len = 0;
    std::uint16_t state = 0;  // speed state (SpeedStates)
    bool real = false;        // real node and the path on the map
    bool from_candidate = false;
    std::uint8_t grace = 0;  // queries left in which a candidate-born path may pass the cap
    std::uint8_t age = 0;    // queries since the path was born of a candidate (saturating)
    bool backfilled = false;  // a candidate traced back over past queries: the next two
    float recent_in = 0;      // hold its recent cost and hidden flags before this node
    std::uint32_t hist_in = 0;
    std::uint8_t hist_len_in = 0;
  };
  // What a candidate's traced-back path needs of a past query's best node.
  struct Past {
    float acc = 0, recent = 0;
    std::uint32_t hist = 0;
    std::uint8_t hist_len = 0;
    double floor = 0;     // the contrast floor of that query
    float elsewhere = 0;  // recent cost of the best established path elsewhere (0: none)
  };
  struct Backfill {
    float incoming = 0, recent_in = 0;
    std::uint32_t hist_in = 0;
    std::uint8_t hist_len_in = 0;
    std::size_t traced = 0;  // past queries on the traced path
    std::size_t evaluations = 0;
    bool beaten = false;  // stopped: its incoming cannot come under `cap` (the rest is not set)
  };
  // `cap`: the incoming cost of the node already at the candidate's frame and speed, less
  // the entry cost (INFINITY: none); a trace that cannot come under it stops, beaten.
  Backfill backfill(const QueryHistory& history, FrameRef c, std::uint16_t state, float reloc,
                    float cap);
  struct Row {
    std::size_t query = 0;
    std::vector<Node> nodes;
    std::size_t live = 0;
    std::uint32_t best = kNone;
    float margin = 0;  // on-map margin of the query (sigma units), the fit chart's cap included
    bool off = false;  // the query is off the map
  };

  void cost_children(const QueryCosts& costs, double contrast_floor);
  bool is_lost(const Node& n) const;
  void release(std::size_t row_index, std::uint32_t node);
  void commit_rows();
  PathEntry entry(const Row& row, const Node& n) const;
  static bool better_parent(const Node& a, const Node& b);
  void emit(const Row& row, const Node& n);

  const ReferenceLayout& layout_;
  SearchConfig config_;
  SpeedStates states_;
  BackgroundSample background_;
  std::deque<Row> rows_;
  std::vector<std::vector<Node>> spare_;  // recycled node vectors of committed rows
  std::vector<PathEntry> committed_;
  std::size_t next_query_ = 0;
  float sigma_ = 1.0f;
  bool sigma_known_ = false;
  bool was_lost_ = false;
  std::size_t since_lost_ = 1000;  // queries since the best path was last lost
  float last_confidence_ = 0;      // of the last answer (relocalization_confidence)
  // The best path's node costs (a hidden node's as m), exponential averages over about 4
  // and 64 queries. The gate (relocalization_confidence) asks the index also when the short
  // one rises a sigma over the long one: the evidence along the path broke off (the drive
  // left the map, or jumped) while no path elsewhere is left to give the margin a meaning -
  // without this a confident path ran on through an off-map stretch and never found the
  // place where the drive came back (tests/test_calibrate.cpp).
  float head_short_ = 0, head_long_ = 0;
  std::size_t rise_run_ = 0;  // queries in a row the short average was a sigma over the long
  // With off_map_margin: the best path's raw cost against the background (z, an average
  // over about 4 queries) and the stream's own fit on the map (speed_model.hpp);
  // evidence_broke() when it no longer stands out, and the margin falls when it deviates.
  OffMapRule off_map_;
  std::size_t map_frames_ = 0;  // frames of every sequence (the standout rule's chance extreme)
  // The last answer was real. With the off-map decision a "no match" asks the gate's
  // candidates whatever its confidence (which is then that of being off the map).
  bool last_real_ = true;
  std::size_t head_samples_ = 0;
  bool evidence_broke() const;
  float junction_ = 0;
  std::deque<Past> past_;  // the best node of the last relocalization_trace + 1 queries, newest first

  // Per-row scratch, reused.
  std::vector<float> cached_costs_;  // raw costs evaluated this row
  std::vector<float> window_;        // raw costs of one traced-back node's window
  // backfill()'s bound on the deeper junctions (per age, minimum over the deeper ones).
  std::vector<double> bound_;
  double bound_floor_e_ = 0;
  bool trace_bound_ = true;  // false: every trace to its full depth (the tests' oracle)
  detail::FrameTable child_index_;
  detail::FrameTable kept_index_;
  std::vector<Node> children_;
  std::vector<std::uint32_t> order_;
  std::vector<std::uint16_t> entry_scratch_;
  std::size_t evaluations_ = 0;
};

// Shared by the lazy and the exact search so both compute bit-identical node costs:
// local contrast of window[center] against window[0 .. n).
// The spread divided by is at least `floor` (SearchConfig::contrast_floor times the
// background spread; 0 = the window's own spread). With `leave_one_out`
// (SearchConfig::contrast_leave_one_out) the mean and spread are those of the other n - 1
// values, and the result is clamped to +-kLeaveOneOutBound sqrt(n - 1).
float local_contrast(const float* window, std::size_t n, std::size_t center, double floor = 0,
                     bool leave_one_out = false);
// Counted in, a window's centre is part of its own mean and spread, so its contrast is at
// least -sqrt(n - 1) (one value under n - 1 equal ones): a clean match earns no more
// evidence a query than a blurred one. Left out, it is unbounded; the clamp keeps one frame
// from outweighing a few queries of evidence and gives the candidate trace its bound.
constexpr double kLeaveOneOutBound = 2.0;

// Keeps the k best of `h` in ranked order (Hypothesis's order); shared by both searches.
void rank_hypotheses(std::size_t k, std::vector<Hypothesis>& h);

}  // namespace seqloc
