#pragma once
// Constructed cost worlds for the graph-search tests: per query and sequence a row of
// costs, filled with background noise and a planted path whose answers are known.
#include <cstdint>
#include <random>
#include <vector>

#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "graph/search_types.hpp"

namespace seqloc::test {

class TableCosts : public QueryCosts {
 public:
  TableCosts(std::size_t queries, std::vector<std::uint32_t> lengths, std::uint64_t seed,
             float lo = 0.6f, float hi = 1.0f)
      : lengths_(std::move(lengths)) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(lo, hi);
    table_.resize(queries);
    for (auto& row : table_) {
      row.resize(lengths_.size());
      for (std::size_t t = 0; t < lengths_.size(); ++t) {
        row[t].resize(lengths_[t]);
        for (auto& v : row[t]) v = u(rng);
      }
    }
  }
  // Plants a match of query q on (t, j): the cell gets `value`, its neighbours `near`.
  void plant(std::size_t q, std::uint32_t t, std::uint32_t j, float value = 0.1f,
             float near = 0.4f) {
    auto& r = table_[q][t];
    if (j > 0) r[j - 1] = std::min(r[j - 1], near);
    if (j + 1 < r.size()) r[j + 1] = std::min(r[j + 1], near);
    r[j] = value;
  }
  void set_query(std::size_t q) { q_ = q; }
  std::size_t query() const { return q_; }
  float cost(std::uint32_t t, std::uint32_t j) const override { return table_[q_][t][j]; }
  float at(std::size_t q, std::uint32_t t, std::uint32_t j) const { return table_[q][t][j]; }
  std::size_t queries() const { return table_.size(); }
  const std::vector<std::uint32_t>& lengths() const { return lengths_; }

 private:
  std::vector<std::uint32_t> lengths_;
  std::vector<std::vector<std::vector<float>>> table_;
  std::size_t q_ = 0;
};

// The queries before the table's current one, as the search's QueryHistory.
class TableHistory : public QueryHistory {
 public:
  explicit TableHistory(const TableCosts& table, std::size_t capacity = 64)
      : table_(table), capacity_(capacity) {}
  std::size_t depth() const override { return std::min(table_.query(), capacity_); }
  const QueryCosts& past(std::size_t age) const override {
    row_.table = &table_;
    row_.q = table_.query() - age;
    return row_;
  }

 private:
  struct Row : QueryCosts {
    const TableCosts* table = nullptr;
    std::size_t q = 0;
    float cost(std::uint32_t t, std::uint32_t j) const override { return table->at(q, t, j); }
  };
  const TableCosts& table_;
  std::size_t capacity_;
  mutable Row row_;
};

// Raw costs, a fixed spread: the constructed worlds' costs are U(0.6, 1) background,
// 0.4 next to a match, 0.1 on it.
inline SearchConfig raw_config() {
  SearchConfig c;
  // The constant-speed model (configs/constant-speed.yaml's), no off-map decision: the
  // tests of the speed model and the margin set those themselves.
  c.speeds = {Speed{1, 1}};
  c.speed_entry_cost = 0.0f;
  c.contrast_floor = 0.0f;
  c.background_frames = 0;
  c.margin_window = 64;
  c.off_map_margin = 0.0f;
  c.normalisation = CostNormalisation::None;
  c.sigma = 0.1f;
  c.non_match_cost = 0.3f;
  c.transition_penalty = 1.0f;
  c.step_min = 0;
  c.step_max = 2;
  c.decay = 0.98f;
  c.expansion_rate = 0.25f;
  c.max_nodes = 256;
  c.hypothesis_radius = 0;
  c.relocalization_candidates = 10;
  c.relocalization_cost = 2.0f;
  c.relocalization_interval = 0;  // candidates only when lost: the tests check that rule
  return c;
}

// Runs a lazy search over every query, candidates from the exhaustive scan when asked.
// With `traced`, candidates are traced back over the queries before (TableHistory).
inline std::vector<QueryAnswer> run_lazy(TableCosts& costs, LazySearch& search,
                                         const ReferenceLayout& layout,
                                         std::vector<PathEntry>* final_path = nullptr,
                                         bool traced = false) {
  TableHistory history(costs);
  std::vector<QueryAnswer> out;
  for (std::size_t q = 0; q < costs.queries(); ++q) {
    costs.set_query(q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates())
      cands = exhaustive_candidates(costs, layout, search.config().relocalization_candidates);
    out.push_back(search.step(costs, cands, traced ? &history : nullptr));
  }
  if (final_path) *final_path = search.finish();
  return out;
}

}  // namespace seqloc::test
