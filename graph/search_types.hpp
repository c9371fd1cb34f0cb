#pragma once
// The vocabulary of the data-association graph (paper 001): a node x(i, t, j) pairs
// query frame i with frame j of reference sequence t. The graph knows nothing of images:
// it asks a cost source for the cost of the current query against (t, j), and a
// reference layout for sequence lengths and in-reference correspondences M(j, t).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "features/frame_links.hpp"
#include "features/frame_ref.hpp"

namespace seqloc {

// Costs of the current query against map frames (lower = more alike). Implementations:
// descriptors of a query against a map's descriptors, a precomputed cost matrix, ...
// Not thread-safe; the search calls it from one thread.
class QueryCosts {
 public:
  virtual ~QueryCosts() = default;
  // Cost of the current query against frame `frame` of sequence `sequence`. Must be finite.
  virtual float cost(std::uint32_t sequence, std::uint32_t frame) const = 0;
  // Costs of frames [first, first + count) of one sequence (a run is cache friendly);
  // the default calls cost() for each.
  virtual void costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
                     float* out) const;
};

// The costs of the queries before the current one, so that a relocalization candidate
// can be judged by the sequence behind it (the last few queries along its diagonal), not
// by one frame. Implementations keep a short ring of past queries.
class QueryHistory {
 public:
  virtual ~QueryHistory() = default;
  // How many queries before the current one can be asked (0 = none).
  virtual std::size_t depth() const = 0;
  // Costs of the query `age` queries before the current one (1 = the previous one),
  // 1 <= age <= depth().
  virtual const QueryCosts& past(std::size_t age) const = 0;
};

// What the search needs of a map: how long each sequence is, and which frames of other
// sequences show the same place as frame j of sequence t (paper 001's M(j, t)). A view of
// a FrameLinks table (features/frame_links.hpp) that someone else owns: the map's own for a
// map (engine's MapLayout), or the one a PlainLayout or LinkedLayout holds. Not copyable:
// searches keep a reference to it.
class ReferenceLayout {
 public:
  explicit ReferenceLayout(const FrameLinks& links) : links_(&links) {}
  // Virtual: the Localizer owns its layout (a MapLayout or a PlainLayout) as a
  // unique_ptr<ReferenceLayout>, and the derived ones own tables.
  virtual ~ReferenceLayout() = default;
  ReferenceLayout(const ReferenceLayout&) = delete;
  ReferenceLayout& operator=(const ReferenceLayout&) = delete;

  std::uint32_t sequence_count() const {
    return static_cast<std::uint32_t>(links_->sequence_count());
  }
  std::uint32_t sequence_length(std::uint32_t sequence) const {
    return links_->sequence_length(sequence);
  }
  std::size_t total_frames() const { return links_->frame_count(); }
  // Frames of other sequences that show the same place as (sequence, frame), as ids;
  // ref() turns each into (sequence, frame). May be empty.
  Span<FrameId> correspondences(std::uint32_t sequence, std::uint32_t frame) const {
    return links_->corresponding(links_->id(sequence, frame));
  }
  FrameRef ref(FrameId id) const { return links_->ref(id); }
  const FrameLinks& links() const { return *links_; }

 protected:
  const FrameLinks* links_;
};

// A layout of sequences without correspondences (a single reference drive, a matrix).
class PlainLayout : public ReferenceLayout {
 public:
  explicit PlainLayout(const std::vector<std::uint32_t>& lengths)
      : ReferenceLayout(own_), own_(lengths) {}

 private:
  FrameLinks own_;  // only its address is taken before it is built
};

// A layout with explicit correspondences. `links` are symmetric pairs (a frame paired with
// itself is dropped); each is stored in both directions, duplicates removed. Throws for a
// frame outside the layout.
class LinkedLayout : public ReferenceLayout {
 public:
  LinkedLayout(const std::vector<std::uint32_t>& lengths,
               const std::vector<std::pair<FrameRef, FrameRef>>& links);

 private:
  FrameLinks own_;
};

// How the raw costs of a query row are turned into node costs.
enum class CostNormalisation : std::uint8_t {
  None,          // raw costs
  LocalContrast  // SeqSLAM: (c - mean) / std over a window along the reference axis
};

std::string to_string(CostNormalisation n);
CostNormalisation parse_cost_normalisation(const std::string& text);

// A speed of the query relative to the map, in map frames per query: a / b (b <= 12).
struct Speed {
  int num = 1, den = 1;
  double value() const { return static_cast<double>(num) / den; }
};
std::string to_string(Speed s);
// "1/4", "3/2", "2" or a decimal with an exact small denominator ("0.5", "1.5").
Speed parse_speed(const std::string& text);
// Nine speeds 1/4 .. 4 (the graph tests' list; default_search_config() adds 4/5 and 5/4).
std::vector<Speed> default_speeds();

// Every parameter of the search; each is a config key of the Localizer. SearchConfig{} is
// the plain constant-speed model of paper 001 (speeds [1], no background, no off-map
// decision, candidates not traced): measured on Nordland winter against summer with LDB 256
// 0.974 within one frame, the graph tests' base and the baseline of `seqloc bench graph`.
// seqloc's default model (LocalizerConfig's, configs/default.yaml) is
// default_search_config() below.
struct SearchConfig {
  // Non-match cost m, in node-cost units (after normalisation): a node costlier than m is
  // hidden ("no match") and enters path costs with the constant cost m.
  float non_match_cost = 1.5f;
  // Speeds the path may hold (map frames per query), ascending, 1 among them. A path's
  // state is (frame, speed a/b, phase r in 0..b-1): at phase r its expected step is
  // floor((r + 1) a / b) - floor(r a / b), so 1/2 steps 0, 1, 0, 1 and 3/2 steps 1, 2, 1, 2
  // at no transition cost. [1] alone is the constant-speed model (expected step 1).
  std::vector<Speed> speeds = {Speed{1, 1}};
  // Moving to the next slower or faster speed of the list, in sigma units.
  float speed_change_cost = 10.0f;
  // A path that enters (at the first query, or by relocalization) at a speed k places from
  // 1 in the list pays k * speed_entry_cost * sigma: speed 1 is the prior, and a look-alike
  // frame does not start a path that stands still on it (slow speeds) for free.
  float speed_entry_cost = 3.0f;
  // Steps around the expected step e: e + step_min - 1 .. e + step_max - 1 frames (with
  // speeds [1]: steps step_min..step_max), each charged penalty * sigma * |step - e|.
  int step_min = 0;
  int step_max = 2;
  float transition_penalty = 6.0f;
  // sigma: the spread of node costs. 1 with LocalContrast; for raw costs either a fixed
  // value (> 0) or 0 = estimated online from the costs the search evaluates.
  float sigma = 0.0f;
  CostNormalisation normalisation = CostNormalisation::LocalContrast;
  int normalisation_window = 10;  // frames (window covers j - w/2 .. j + w/2)
  // Local contrast divides by max(window spread, contrast_floor * background spread): a
  // frame among far worse neighbours (a tunnel's edge) does not look like a strong match
  // when it is only a little better than they are. 0 = the window's spread alone.
  float contrast_floor = 0.0f;
  // Local contrast of a frame against the other frames of its window only (the frame left
  // out of the mean and spread it is measured by). Counted in, a strong match inflates its
  // own window's spread, and its contrast can never pass -sqrt(window - 1): on the synthetic
  // matrix of `seqloc synth matrix` the true frame (10 background spreads out) scored -3.4,
  // barely more than the best of a noise path's fan-out (about -1.5), so a return to the map
  // or a corrected speed took 5-6 queries to earn its margin. Off in the default too: left
  // out, that matrix's seeds 2 and 3 gain, but seed 1 and the graph on FAB-MAP costs lose
  // (docs/graph-search.md, "The frame left out of its own window").
  bool contrast_leave_one_out = false;
  // Map frames (evenly spread over the map) costed every query as the background for the
  // contrast floor: the query's costs elsewhere in the map. 0 = none (no floor).
  std::size_t background_frames = 0;
  // On or off the map, decided per query. Each path also carries a recent cost: node costs
  // and transitions (a relocalization edge's cost too) over about margin_window queries, an
  // exponential sum. The margin is how much lower (sigma units) the best path's recent cost
  // is than that of the best established path elsewhere: farther than
  // distinct_radius frames from the head and from the head's correspondences, and not born of
  // a relocalization candidate in the last 8 queries. Off the map every path fits noise and
  // the best one elsewhere is about as good; on it the true path is well ahead. A margin below
  // off_map_margin: the query is answered "no match" (0 = never). The decision does not feed
  // "lost": while lost, free candidates every query would replace every path elsewhere, and
  // the margin, with nothing established to compare with, would freeze. With
  // off_map_margin > 0 and background_frames > 0 the margin also falls when the best path's
  // fit against the background leaves the stream's own on-map fit (FitChart, speed_model.hpp).
  int distinct_radius = 20;
  int margin_window = 64;
  float off_map_margin = 0.0f;
  // confidence = 1 / (1 + exp(-confidence_slope * (margin - confidence_center))) that the
  // query is on the map: for a real answer that it is right, for a hidden one 1 minus that.
  float confidence_center = 4.0f;
  float confidence_slope = 1.0f;
  // Accumulated cost decay: acc = node + transition + decay * acc(parent); 1 = plain sum.
  float decay = 0.98f;
  // Expansion rate in (0, 1]: nodes whose accumulated cost is within
  // sigma * (1 / rate - 1) of the best are expanded; 1 = greedy, -> 0 = every node.
  float expansion_rate = 0.05f;
  // Hard bound on the nodes kept per query row (bounded time on ambiguous stretches).
  std::size_t max_nodes = 32;
  // Nodes closer than this many frames to a better kept node of the same sequence are
  // dropped as the same hypothesis (0 = keep every node within the margin).
  int hypothesis_radius = 0;
  // Extra cost of an edge through a correspondence to another sequence.
  float switch_cost = 0.0f;
  // Lost when more than lost_fraction of the last lost_window path nodes are hidden.
  int lost_window = 5;
  float lost_fraction = 0.8f;
  // Relocalization edges (E^l): candidates from the index, linked to the best node, with
  // this extra cost (in sigma units) while the best path is not lost, and none while it is.
  std::size_t relocalization_candidates = 10;
  float relocalization_cost = 12.0f;
  // Also add candidates every this many queries while not lost (0 = only when lost):
  // on weak descriptors a wrong start is never "lost" (its costs look ordinary), and
  // fresh candidates beside the current paths let the costs correct it.
  std::size_t relocalization_interval = 2;
  // Those periodic candidates only while the last answer's confidence is below this value
  // (0 = on the fixed schedule): the index is asked when the search is unsure, not every
  // few queries of a confident track. Being lost or starting asks it whatever this says.
  float relocalization_confidence = 0.9f;
  // Queries back a candidate's path is traced along its speed (0 = not traced): with a
  // QueryHistory the search costs those past nodes as it costed them then and joins the
  // path to the best node of the query where that is cheapest (LazySearch::step).
  std::size_t relocalization_trace = 0;
  // A candidate that stands out (OffMapRule::stands_out: its raw cost fits like the
  // stream's own sure answers, and those lie beyond the best chance frame of the map)
  // enters without relocalization_cost, in both searches, unless it is at the head's place
  // (distinct_radius). The relocalization cost keeps a false match from hijacking a good
  // path; a candidate that cannot be a chance frame needs no such guard. On the synthetic
  // matrix it was what held the return to 5-6 queries; on weak streams it never applies.
  bool standout_entry = false;
  static constexpr std::size_t kMaxRelocalizationTrace = 256;
  // Rows kept for the final path before the oldest is committed even if hypotheses still
  // disagree (bounds memory on an endless stream).
  std::size_t max_lag = 500;

  // Throws seqloc::Error naming the first bad field.
  void validate() const;
};

// seqloc's default model (issue 11; docs/graph-search.md): speeds 1/4 .. 4 in the path's
// state, candidates traced back 32 queries, local contrast over 16 frames with a background
// floor of 64 frames, and the off-map decision ("no match" below a margin of 5). The values
// of configs/default.yaml; a test holds the two the same.
SearchConfig default_search_config();

// The answer for one query, as soon as it arrives.
struct QueryAnswer {
  std::size_t query = 0;
  bool has_node = false;         // false only before any candidate was given
  FrameRef match;                // head of the best path
  bool real = false;             // real node (a match); false = hidden ("no match")
  float cost = 0;                // node cost of the head (after normalisation)
  float raw_cost = 0;            // the cost source's cost of the head
  float accumulated = 0;         // accumulated path cost of the head
  float margin = 0;              // on-map margin in sigma units (see SearchConfig); may be inf
  Speed speed;                   // the head's speed state
  // How sure the search is that this answer is right, in [0, 1] (calibrated: of the answers
  // given confidence c, about a share c are right). For a hidden answer: that "no match" is
  // right, i.e. that the query is off the map.
  float confidence = 0;
  bool lost = false;             // the best path is lost after this query
  bool relocalized = false;      // was lost before this query, is not now
  bool used_candidates = false;  // relocalization candidates were added for this query
  std::size_t evaluations = 0;   // cost evaluations for this query
  std::size_t nodes = 0;         // nodes kept in this query's row
};

// One hypothesis a search holds after a query: a frame, its accumulated path cost and its
// node cost. Ranked best first by (accumulated, node cost, frame), the head's own order,
// so the first is the answer; for Recall@N and the "at least one" metric of the searches.
struct Hypothesis {
  FrameRef ref;
  float accumulated = 0;
  float cost = 0;
};

// One entry of the final best path (a query whose answer can no longer change).
struct PathEntry {
  std::size_t query = 0;
  FrameRef match;
  bool real = false;
  float cost = 0;
  float raw_cost = 0;
  float confidence = 0;  // as QueryAnswer::confidence, for the final answer
};

}  // namespace seqloc
