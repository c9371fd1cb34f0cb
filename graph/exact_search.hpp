#pragma once
// The exact online search: the same costs and transition rules as LazySearch, solved by
// dynamic programming over every reference frame at every query (the ceiling the lazy
// search approaches, and its test oracle: with an expansion rate near 0, no node cap and
// every frame as candidate, the lazy search must give the same answers).
// Cost per query: every frame and speed state of the map (O(N * states * fan-out));
// memory: one back-pointer per frame and state per query when the final path is kept.
#include <cstdint>
#include <limits>
#include <vector>

#include "graph/search_types.hpp"
#include "graph/speed_model.hpp"

namespace seqloc {

class ExactSearch {
 public:
  ExactSearch(const ReferenceLayout& layout, SearchConfig config, bool keep_path = true);

  QueryAnswer step(const QueryCosts& costs);
  // The best path over every query so far (needs keep_path).
  std::vector<PathEntry> final_path() const;
  std::size_t queries() const { return queries_; }
  // The k best frames after the last query (finite accumulated cost), best first.
  void ranked(std::size_t k, std::vector<Hypothesis>& out) const;

 private:
  static constexpr std::uint32_t kNone = 0xffffffffu;
  std::size_t global(FrameRef r) const { return first_[r.sequence] + r.frame; }

  const ReferenceLayout& layout_;
  SearchConfig config_;
  SpeedStates states_;
  BackgroundSample background_;
  std::size_t ns_ = 1;  // speed states per frame; state index = frame * ns_ + state
  bool keep_path_;
  std::vector<std::size_t> first_;
  std::vector<FrameRef> refs_;
  std::size_t total_ = 0;
  std::size_t queries_ = 0;
  float sigma_ = 1.0f;
  bool sigma_known_ = false;
  bool was_lost_ = false;
  std::size_t since_lost_ = 1000;
  std::size_t best_ = 0;
  float last_margin_ = std::numeric_limits<float>::infinity();

  // Per frame: raw and node cost, z against the background, the previous query's costs.
  std::vector<float> raw_, cost_, prev_cost_;
  // Per (frame, state).
  std::vector<float> acc_, next_acc_, incoming_, trans_, recent_, next_recent_;
  std::vector<std::uint32_t> hist_, next_hist_, parent_;
  std::vector<std::uint8_t> len_, next_len_, cand_, age_, next_age_;
  std::vector<std::vector<std::uint32_t>> back_;  // per query: parent of each (frame, state)
  std::vector<std::vector<float>> path_cost_, path_raw_;  // per query, when keep_path
  std::vector<float> path_margin_;                        // per query, when keep_path
  std::vector<bool> path_off_;                            // per query: off the map
  OffMapRule off_map_;  // the fit chart and the first fix
  std::vector<float> window_;
};

}  // namespace seqloc
