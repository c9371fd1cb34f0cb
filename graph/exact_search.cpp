#include "graph/exact_search.hpp"

#include <algorithm>
#include <cmath>

#include "features/error.hpp"
#include "graph/lazy_search.hpp"

namespace seqloc {

ExactSearch::ExactSearch(const ReferenceLayout& layout, SearchConfig config, bool keep_path)
    : layout_(layout), config_(config), keep_path_(keep_path) {
  config_.validate();
  for (std::uint32_t t = 0; t < layout_.sequence_count(); ++t) {
    first_.push_back(total_);
    for (std::uint32_t j = 0; j < layout_.sequence_length(t); ++j) refs_.push_back({t, j});
    total_ += layout_.sequence_length(t);
  }
  if (total_ == 0) throw Error("exact search: the map has no frames");
  if (config_.sigma > 0) {
    sigma_ = config_.sigma;
    sigma_known_ = true;
  } else if (config_.normalisation == CostNormalisation::LocalContrast) {
    sigma_known_ = true;
  }
  for (auto* v : {&acc_, &next_acc_, &raw_, &cost_, &incoming_}) v->assign(total_, 0.0f);
  hist_.assign(total_, 0);
  next_hist_.assign(total_, 0);
  parent_.assign(total_, kNone);
  len_.assign(total_, 0);
  next_len_.assign(total_, 0);
}

QueryAnswer ExactSearch::step(const QueryCosts& costs) {
  // Raw costs of every frame, then node costs (the same local contrast as the lazy search).
  for (std::uint32_t t = 0; t < layout_.sequence_count(); ++t) {
    const std::uint32_t len = layout_.sequence_length(t);
    if (len) costs.costs(t, 0, len, raw_.data() + first_[t]);
  }
  for (std::size_t g = 0; g < total_; ++g)
    if (!std::isfinite(raw_[g]))
      throw Error("exact search: the cost source gave a non-finite cost for sequence " +
                  std::to_string(refs_[g].sequence) + ", frame " + std::to_string(refs_[g].frame));
  const std::int64_t half = config_.normalisation_window / 2;
  for (std::uint32_t t = 0; t < layout_.sequence_count(); ++t) {
    const std::int64_t len = layout_.sequence_length(t);
    const float* row = raw_.data() + first_[t];
    for (std::int64_t j = 0; j < len; ++j) {
      float& c = cost_[first_[t] + static_cast<std::size_t>(j)];
      if (config_.normalisation == CostNormalisation::None) {
        c = row[j];
        continue;
      }
      const std::int64_t lo = std::max<std::int64_t>(0, j - half);
      const std::int64_t hi = std::min<std::int64_t>(len - 1, j + half);
      window_.assign(row + lo, row + hi + 1);
      c = local_contrast(window_.data(), window_.size(), static_cast<std::size_t>(j - lo));
    }
  }

  const float sigma = sigma_;
  const float pen = config_.transition_penalty * sigma;
  const bool first = queries_ == 0;
  std::fill(incoming_.begin(), incoming_.end(), INFINITY);
  std::fill(parent_.begin(), parent_.end(), kNone);
  if (first) {
    std::fill(incoming_.begin(), incoming_.end(), 0.0f);
  } else {
    // Ties as the lazy search breaks them: the parent with the lower node cost, then the
    // lower frame (sources come in frame order, so "not better" keeps the earlier one).
    auto relax = [&](std::size_t target, float value, std::size_t source) {
      if (value < incoming_[target] ||
          (value == incoming_[target] && parent_[target] != kNone &&
           prev_cost_[source] < prev_cost_[parent_[target]])) {
        incoming_[target] = value;
        parent_[target] = static_cast<std::uint32_t>(source);
      }
    };
    for (std::size_t g = 0; g < total_; ++g) {
      const FrameRef p = refs_[g];
      const float base = config_.decay * acc_[g];
      const std::int64_t len = layout_.sequence_length(p.sequence);
      for (int d = config_.step_min; d <= config_.step_max; ++d) {
        const std::int64_t k = static_cast<std::int64_t>(p.frame) + d;
        if (k < 0 || k >= len) continue;
        relax(first_[p.sequence] + static_cast<std::size_t>(k),
              base + pen * static_cast<float>(std::abs(d - 1)), g);
      }
      std::size_t ncorr = 0;
      const FrameRef* corr = layout_.correspondences(p.sequence, p.frame, &ncorr);
      for (std::size_t c = 0; c < ncorr; ++c) {
        const std::int64_t clen = layout_.sequence_length(corr[c].sequence);
        for (int d = config_.step_min; d <= config_.step_max; ++d) {
          const std::int64_t k = static_cast<std::int64_t>(corr[c].frame) + d;
          if (k < 0 || k >= clen) continue;
          relax(first_[corr[c].sequence] + static_cast<std::size_t>(k),
                base + pen * static_cast<float>(std::abs(d - 1)) + config_.switch_cost * sigma, g);
        }
      }
    }
    if (since_lost_ < static_cast<std::size_t>(config_.lost_window)) {
      // The lazy search's rule: while lost and for lost_window queries after, relocalization
      // edges to every frame - at no extra cost while lost, at relocalization_cost after.
      const float reloc =
          config_.decay * acc_[best_] + (was_lost_ ? 0.0f : config_.relocalization_cost * sigma);
      for (std::size_t g = 0; g < total_; ++g) relax(g, reloc, best_);
    }
  }

  const float m = config_.non_match_cost;
  const std::uint32_t window = static_cast<std::uint32_t>(config_.lost_window);
  const std::uint32_t wmask = window >= 32 ? ~0u : ((1u << window) - 1u);
  std::size_t best = total_;
  for (std::size_t g = 0; g < total_; ++g) {
    if (!std::isfinite(incoming_[g])) {
      next_acc_[g] = INFINITY;
      next_hist_[g] = 0;
      next_len_[g] = 0;
      continue;
    }
    const bool hidden = cost_[g] > m;
    next_acc_[g] = incoming_[g] + (hidden ? m : cost_[g]);
    if (parent_[g] != kNone) {
      next_hist_[g] = ((hist_[parent_[g]] << 1) | (hidden ? 1u : 0u)) & wmask;
      next_len_[g] =
          static_cast<std::uint8_t>(std::min<std::uint32_t>(len_[parent_[g]] + 1u, window));
    } else {
      next_hist_[g] = hidden ? 1u : 0u;
      next_len_[g] = 1;
    }
    // Ties as the lazy search breaks them: the lower unclamped node cost, then the frame.
    if (best == total_ || next_acc_[g] < next_acc_[best] ||
        (next_acc_[g] == next_acc_[best] && cost_[g] < cost_[best]))
      best = g;
  }
  if (!sigma_known_) {
    double sum = 0, ss = 0;
    for (float v : raw_) sum += v;
    const double mean = sum / static_cast<double>(total_);
    for (float v : raw_) ss += (v - mean) * (v - mean);
    const double sd = std::sqrt(ss / static_cast<double>(total_));
    if (sd > 0)
      sigma_ = first ? static_cast<float>(sd) : 0.95f * sigma_ + 0.05f * static_cast<float>(sd);
  }
  prev_cost_ = cost_;
  acc_.swap(next_acc_);
  hist_.swap(next_hist_);
  len_.swap(next_len_);
  if (keep_path_) {
    back_.push_back(parent_);
    path_cost_.push_back(cost_);
    path_raw_.push_back(raw_);
  }
  best_ = best;

  QueryAnswer a;
  a.query = queries_;
  a.has_node = true;
  a.match = refs_[best];
  a.cost = cost_[best];
  a.raw_cost = raw_[best];
  a.real = !(cost_[best] > m);
  a.accumulated = acc_[best];
  const int hidden = __builtin_popcount(hist_[best] & ((1u << len_[best]) - 1u));
  a.lost = static_cast<float>(hidden) > config_.lost_fraction * static_cast<float>(len_[best]);
  a.relocalized = was_lost_ && !a.lost;
  a.used_candidates = first || since_lost_ < static_cast<std::size_t>(config_.lost_window);
  a.evaluations = total_;
  a.nodes = total_;
  was_lost_ = a.lost;
  since_lost_ = a.lost ? 0 : since_lost_ + 1;
  ++queries_;
  return a;
}

std::vector<PathEntry> ExactSearch::final_path() const {
  if (!keep_path_) throw Error("exact search: the final path was not kept");
  std::vector<PathEntry> path(queries_);
  std::size_t g = best_;
  for (std::size_t q = queries_; q-- > 0;) {
    PathEntry& e = path[q];
    e.query = q;
    e.match = refs_[g];
    e.cost = path_cost_[q][g];
    e.raw_cost = path_raw_[q][g];
    e.real = !(e.cost > config_.non_match_cost);
    const std::uint32_t p = back_[q][g];
    if (p == kNone) {
      // Only the first query has no parent.
      g = 0;
    } else {
      g = p;
    }
  }
  return path;
}

void ExactSearch::ranked(std::size_t k, std::vector<Hypothesis>& out) const {
  out.clear();
  if (queries_ == 0) return;
  for (std::size_t g = 0; g < total_; ++g)
    if (std::isfinite(acc_[g])) out.push_back({refs_[g], acc_[g], cost_[g]});
  rank_hypotheses(k, out);
}

}  // namespace seqloc
