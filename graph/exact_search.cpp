#include "graph/exact_search.hpp"

#include <algorithm>
#include <cmath>

#include "graph/lazy_search.hpp"
#include "io/error.hpp"

namespace seqloc {

ExactSearch::ExactSearch(const ReferenceLayout& layout, SearchConfig config, bool keep_path)
    : layout_(layout),
      config_((config.validate(), config)),
      states_(config_.speeds),
      background_(layout, config_.background_frames),
      ns_(states_.size()),
      keep_path_(keep_path) {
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
  for (auto* v : {&raw_, &cost_}) v->assign(total_, 0.0f);
  const std::size_t n = total_ * ns_;
  for (auto* v : {&acc_, &next_acc_, &incoming_, &trans_, &recent_, &next_recent_})
    v->assign(n, 0.0f);
  age_.assign(n, 0);
  next_age_.assign(n, 0);
  hist_.assign(n, 0);
  next_hist_.assign(n, 0);
  parent_.assign(n, kNone);
  len_.assign(n, 0);
  next_len_.assign(n, 0);
  cand_.assign(n, 0);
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
  const Background bg = background_.measure(costs);
  const double floor = config_.contrast_floor * bg.spread;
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
      c = local_contrast(window_.data(), window_.size(), static_cast<std::size_t>(j - lo), floor,
                         config_.contrast_leave_one_out);
    }
  }

  const float sigma = sigma_;
  const bool first = queries_ == 0;
  // Entering at another speed than 1 costs its speed changes (the lazy search's rule).
  auto entry_cost = [&](std::uint16_t st) {
    return config_.speed_entry_cost * sigma * static_cast<float>(states_.changes_from_one(st));
  };
  const std::size_t n = total_ * ns_;
  std::fill(incoming_.begin(), incoming_.end(), INFINITY);
  std::fill(parent_.begin(), parent_.end(), kNone);
  std::fill(cand_.begin(), cand_.end(), std::uint8_t{0});
  std::fill(trans_.begin(), trans_.end(), 0.0f);
  if (first) {
    // Every frame is a candidate of the first query, at every speed (as in the lazy search).
    for (std::size_t g = 0; g < total_; ++g)
      for (const std::uint16_t st : states_.entries()) {
        incoming_[g * ns_ + st] = entry_cost(st);
        trans_[g * ns_ + st] = entry_cost(st);
        cand_[g * ns_ + st] = 1;
      }
  } else {
    // Ties as the lazy search breaks them: the parent with the lower node cost, then the
    // lower (frame, state) (sources come in that order, so "not better" keeps the earlier).
    auto relax = [&](std::size_t target, float value, float trans, std::size_t source,
                     bool candidate) {
      if (value < incoming_[target] ||
          (value == incoming_[target] && parent_[target] != kNone &&
           (prev_cost_[source / ns_] < prev_cost_[parent_[target] / ns_] ||
            (prev_cost_[source / ns_] == prev_cost_[parent_[target] / ns_] &&
             source < parent_[target])))) {
        incoming_[target] = value;
        parent_[target] = static_cast<std::uint32_t>(source);
        cand_[target] = candidate ? 1 : 0;
        trans_[target] = trans;
      }
    };
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(acc_[i])) continue;
      const std::size_t g = i / ns_;
      const auto st = static_cast<std::uint16_t>(i % ns_);
      const FrameRef p = refs_[g];
      const float base = config_.decay * acc_[i];
      for_each_transition(layout_, states_, config_, sigma, p, st,
                          [&](FrameRef to, std::uint16_t state, float trans) {
                            relax((first_[to.sequence] + to.frame) * ns_ + state, base + trans,
                                  trans, i, false);
                          });
    }
    if (since_lost_ < static_cast<std::size_t>(config_.lost_window)) {
      // The lazy search's rule: while lost and for lost_window queries after, relocalization
      // edges to every frame - at no extra cost while lost, at relocalization_cost after.
      // A frame that stands out enters free (the lazy search's rule, OffMapRule::stands_out).
      const float base = config_.decay * acc_[best_];
      const float extra = was_lost_ ? 0.0f : config_.relocalization_cost * sigma;
      // The limit once a query (not once a frame); -inf where no frame can stand out.
      const double limit = extra > 0 ? off_map_.standout_limit(total_, config_) : -INFINITY;
      for (std::size_t g = 0; g < total_; ++g) {
        const bool enters_free =
            OffMapRule::stands_out(raw_[g], bg, limit) &&
            distinct_place(layout_, refs_[best_ / ns_], refs_[g], config_.distinct_radius);
        const float reloc = base + (enters_free ? 0.0f : extra);
        for (const std::uint16_t st : states_.entries())
          relax(g * ns_ + st, reloc + entry_cost(st), reloc - base + entry_cost(st), best_, true);
      }
    }
  }

  const float m = config_.non_match_cost;
  const float keep_recent = 1.0f - 1.0f / static_cast<float>(config_.margin_window);
  const std::uint32_t window = static_cast<std::uint32_t>(config_.lost_window);
  const std::uint32_t wmask = window >= 32 ? ~0u : ((1u << window) - 1u);
  std::size_t best = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(incoming_[i])) {
      next_acc_[i] = INFINITY;
      next_hist_[i] = 0;
      next_len_[i] = 0;
      next_age_[i] = 0;
      continue;
    }
    const std::size_t g = i / ns_;
    const bool hidden = cost_[g] > m;
    next_acc_[i] = incoming_[i] + (hidden ? m : cost_[g]);
    next_recent_[i] = (hidden ? m : cost_[g]) + trans_[i] +
                      (parent_[i] != kNone ? keep_recent * recent_[parent_[i]] : 0.0f);
    next_age_[i] = cand_[i] || parent_[i] == kNone
                       ? std::uint8_t{0}
                       : static_cast<std::uint8_t>(std::min(255, age_[parent_[i]] + 1));
    const bool real = !hidden;
    if (parent_[i] != kNone) {
      next_hist_[i] = ((hist_[parent_[i]] << 1) | (real ? 0u : 1u)) & wmask;
      next_len_[i] =
          static_cast<std::uint8_t>(std::min<std::uint32_t>(len_[parent_[i]] + 1u, window));
    } else {
      next_hist_[i] = real ? 0u : 1u;
      next_len_[i] = 1;
    }
    // Ties as the lazy search breaks them: the lower unclamped node cost, then the frame
    // and state.
    if (best == n || next_acc_[i] < next_acc_[best] ||
        (next_acc_[i] == next_acc_[best] &&
         (cost_[g] < cost_[best / ns_] ||
          (cost_[g] == cost_[best / ns_] && !cand_[i] && cand_[best]))))
      best = i;
  }
  // The on-map margin (the lazy search's rule): the best state against the best established
  // one at another place.
  float margin = INFINITY;
  bool off = false;
  {
    const FrameRef head = refs_[best / ns_];
    float far_best = INFINITY;
    for (std::size_t g = 0; g < total_; ++g) {
      bool checked = false, distinct = false;
      for (std::size_t i = g * ns_; i < (g + 1) * ns_; ++i) {
        if (i == best || next_age_[i] < kEstablishedAge || !(next_recent_[i] < far_best)) continue;
        if (!checked) {
          distinct = distinct_place(layout_, head, refs_[g], config_.distinct_radius);
          checked = true;
        }
        if (distinct) far_best = next_recent_[i];
      }
    }
    // No established path elsewhere: the previous query's margin (the lazy search's rule).
    margin = !std::isinf(far_best) ? (far_best - next_recent_[best]) / sigma
             : next_age_[best] >= kEstablishedAge ? INFINITY
             : first ? 0.0f
                     : young_head_margin(last_margin_, config_);
    // The off-map rule (the lazy search's OffMapRule; a young head inherits the capped
    // margin).
    const OffMapRule::Decision d =
        off_map_.decide(margin, raw_[best / ns_], bg, !(cost_[best / ns_] > m), config_);
    margin = d.margin;
    off = d.off;
    last_margin_ = margin;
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
  age_.swap(next_age_);
  recent_.swap(next_recent_);
  if (keep_path_) {
    back_.push_back(parent_);
    path_cost_.push_back(cost_);
    path_raw_.push_back(raw_);
    path_margin_.push_back(margin);
    path_off_.push_back(off);
  }
  best_ = best;

  const std::size_t bg_frame = best / ns_;
  QueryAnswer a;
  a.query = queries_;
  a.has_node = true;
  a.match = refs_[bg_frame];
  a.cost = cost_[bg_frame];
  a.raw_cost = raw_[bg_frame];
  a.margin = margin;
  a.speed = states_.speed(static_cast<std::uint16_t>(best % ns_));
  a.real = !(cost_[bg_frame] > m) && !off;
  {
    const float on = on_map_confidence(margin, config_);
    a.confidence = a.real ? on : 1.0f - on;
  }
  a.accumulated = acc_[best];
  const int hidden = __builtin_popcount(hist_[best] & ((1u << len_[best]) - 1u));
  a.lost = static_cast<float>(hidden) > config_.lost_fraction * static_cast<float>(len_[best]);
  a.relocalized = was_lost_ && !a.lost;
  a.used_candidates = first || since_lost_ < static_cast<std::size_t>(config_.lost_window);
  a.evaluations = total_ + background_.size();
  a.nodes = n;
  was_lost_ = a.lost;
  since_lost_ = a.lost ? 0 : since_lost_ + 1;
  ++queries_;
  return a;
}

std::vector<PathEntry> ExactSearch::final_path() const {
  if (!keep_path_) throw Error("exact search: the final path was not kept");
  std::vector<PathEntry> path(queries_);
  std::size_t i = best_;
  for (std::size_t q = queries_; q-- > 0;) {
    PathEntry& e = path[q];
    const std::size_t g = i / ns_;
    e.query = q;
    e.match = refs_[g];
    e.cost = path_cost_[q][g];
    e.raw_cost = path_raw_[q][g];
    const float margin = path_margin_[q];
    const bool off = path_off_[q];
    e.real = !(e.cost > config_.non_match_cost) && !off;
    const float on = on_map_confidence(margin, config_);
    e.confidence = e.real ? on : 1.0f - on;
    const std::uint32_t p = back_[q][i];
    // Only the first query has no parent.
    i = p == kNone ? 0 : p;
  }
  return path;
}

void ExactSearch::ranked(std::size_t k, std::vector<Hypothesis>& out) const {
  out.clear();
  if (queries_ == 0) return;
  for (std::size_t g = 0; g < total_; ++g) {
    // A frame's best speed state (the lowest accumulated cost, then the lower state).
    std::size_t b = g * ns_;
    for (std::size_t i = g * ns_ + 1; i < (g + 1) * ns_; ++i)
      if (acc_[i] < acc_[b]) b = i;
    if (std::isfinite(acc_[b])) out.push_back({refs_[g], acc_[b], cost_[g]});
  }
  rank_hypotheses(k, out);
}

}  // namespace seqloc
