#include "graph/lazy_search.hpp"

#include <algorithm>
#include <cmath>

#include "io/error.hpp"

namespace seqloc {

float local_contrast(const float* window, std::size_t n, std::size_t center, double floor,
                     bool leave_one_out) {
  if (n < 2) return 0.0f;
  // Four partial sums a pass: four independent chains of additions instead of one (the
  // speed model calls this about a thousand times a query, on windows of 11 values). The
  // exact search calls this function too, so both searches see the same numbers.
  double s[4] = {0, 0, 0, 0};
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4)
    for (std::size_t i = 0; i < 4; ++i) s[i] += window[k + i];
  for (; k < n; ++k) s[0] += window[k];
  // Left out, the centre is measured against the other n - 1 frames only.
  const double others = leave_one_out ? static_cast<double>(n - 1) : static_cast<double>(n);
  const double total = (s[0] + s[1]) + (s[2] + s[3]);
  const double mean = (leave_one_out ? total - window[center] : total) / others;
  double q[4] = {0, 0, 0, 0};
  for (k = 0; k + 4 <= n; k += 4)
    for (std::size_t i = 0; i < 4; ++i) {
      const double d = window[k + i] - mean;
      q[i] += d * d;
    }
  for (; k < n; ++k) {
    const double d = window[k] - mean;
    q[0] += d * d;
  }
  double ss = (q[0] + q[1]) + (q[2] + q[3]);
  const double dc = window[center] - mean;
  if (leave_one_out) ss = std::max(0.0, ss - dc * dc);
  const double sd = std::sqrt(ss / others);
  const double spread = std::max(sd, floor);
  // A flat window (identical frames, a tunnel) carries no contrast: neither a match nor
  // a mismatch, the cost is the window's mean level 0. Left out, a flat rest with the floor
  // 0 gives no spread to measure the centre by: 0 too.
  if (!((leave_one_out ? spread : sd) > 1e-9 * (std::abs(mean) + 1.0))) return 0.0f;
  const double c = dc / spread;
  if (!leave_one_out) return static_cast<float>(c);
  const double bound = kLeaveOneOutBound * std::sqrt(static_cast<double>(n - 1));
  return static_cast<float>(std::clamp(c, -bound, bound));
}

LazySearch::LazySearch(const ReferenceLayout& layout, SearchConfig config)
    : layout_(layout),
      config_((config.validate(), config)),
      states_(config_.speeds),
      background_(layout, config_.background_frames) {
  for (std::uint32_t t = 0; t < layout_.sequence_count(); ++t)
    map_frames_ += layout_.sequence_length(t);
  if (layout_.sequence_count() == 0) throw Error("search: the map has no sequences");
  if (layout_.sequence_count() > 65535)
    throw Error("search: a map of more than 65535 sequences is not supported");
  if (config_.sigma > 0) {
    sigma_ = config_.sigma;
    sigma_known_ = true;
  } else if (config_.normalisation == CostNormalisation::LocalContrast) {
    sigma_ = 1.0f;  // normalised costs are in units of their local spread
    sigma_known_ = true;
  }
}

bool LazySearch::is_lost(const Node& n) const {
  if (n.hist_len == 0) return true;
  const std::uint32_t mask = n.hist_len >= 32 ? ~0u : ((1u << n.hist_len) - 1u);
  const int hidden = __builtin_popcount(n.hist & mask);
  return static_cast<float>(hidden) > config_.lost_fraction * static_cast<float>(n.hist_len);
}

bool LazySearch::evidence_broke() const {
  constexpr std::size_t kWarmUp = 8;  // queries before the averages mean anything
  if (head_samples_ < kWarmUp) return false;
  // Risen for two queries in a row: one poor query (a blurred frame, a head a frame out of
  // step for one query) lifts the short average by up to a quarter of the cost range
  // (step(), the limit), and is not evidence that broke off.
  if (rise_run_ >= 2) return true;
  // With the off-map decision: the best path's raw costs no longer stand out from the
  // background by kBackgroundZ spreads. A path run on off the map through background has z
  // about -0.5, on the map about -1.6 (Nordland, docs/graph-search.md); without this the
  // gate kept the paths elsewhere away and the margin could not fall.
  constexpr float kBackgroundZ = 1.5f;
  return config_.off_map_margin > 0 && off_map_.fit().valid() && off_map_.fit().z() > -kBackgroundZ;
}

bool LazySearch::needs_candidates() const {
  if (rows_.empty()) return true;
  if (config_.relocalization_interval > 0 && next_query_ % config_.relocalization_interval == 0 &&
      (config_.relocalization_confidence <= 0 ||
       last_confidence_ < config_.relocalization_confidence ||
       (config_.off_map_margin > 0 && !last_real_) || evidence_broke()))
    return true;
  // Recently lost: one real node by chance (a random frame off the map that happens to look
  // alike) ends "lost", so candidates keep coming until lost_window queries in a row were
  // not lost.
  if (since_lost_ < static_cast<std::size_t>(config_.lost_window)) return true;
  const Row& last = rows_.back();
  return is_lost(last.nodes[last.best]);
}

void LazySearch::cost_children(const QueryCosts& costs, double contrast_floor) {
  // Children sorted by frame form runs whose cost windows touch; each run's raw costs are
  // asked of the source in one call, and each child's window is a slice of that buffer:
  // every raw cost is evaluated once per query, and the node cost is computed by the same
  // local_contrast() on the same values as the exact search.
  const bool contrast = config_.normalisation == CostNormalisation::LocalContrast;
  const std::int64_t half = contrast ? config_.normalisation_window / 2 : 0;
  order_.resize(children_.size());
  for (std::uint32_t k = 0; k < order_.size(); ++k) order_[k] = k;
  std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
    const FrameRef& x = children_[a].ref;
    const FrameRef& y = children_[b].ref;
    return x.sequence != y.sequence ? x.sequence < y.sequence : x.frame < y.frame;
  });
  cached_costs_.clear();
  std::size_t i = 0;
  while (i < order_.size()) {
    const std::uint32_t seq = children_[order_[i]].ref.sequence;
    const std::int64_t len = layout_.sequence_length(seq);
    std::size_t e = i + 1;
    while (e < order_.size() && children_[order_[e]].ref.sequence == seq &&
           static_cast<std::int64_t>(children_[order_[e]].ref.frame) -
                   static_cast<std::int64_t>(children_[order_[e - 1]].ref.frame) <=
               2 * half + 1)
      ++e;
    const std::int64_t lo =
        std::max<std::int64_t>(0, static_cast<std::int64_t>(children_[order_[i]].ref.frame) - half);
    const std::int64_t hi = std::min<std::int64_t>(
        len - 1, static_cast<std::int64_t>(children_[order_[e - 1]].ref.frame) + half);
    const std::size_t base = cached_costs_.size();
    cached_costs_.resize(base + static_cast<std::size_t>(hi - lo + 1));
    float* run = cached_costs_.data() + base;
    costs.costs(seq, static_cast<std::uint32_t>(lo), static_cast<std::uint32_t>(hi - lo + 1), run);
    for (std::int64_t k = 0; k <= hi - lo; ++k)
      if (!std::isfinite(run[k]))
        throw Error("search: the cost source gave a non-finite cost for sequence " +
                    std::to_string(seq) + ", frame " + std::to_string(lo + k));
    // Children of one frame in other speed states are adjacent (sorted by frame) and share
    // the frame's cost: computed once (local contrast was a third of a speed-model query).
    std::int64_t last_j = -1;
    float last_cost = 0;
    for (std::size_t c = i; c < e; ++c) {
      Node& n = children_[order_[c]];
      const std::int64_t j = n.ref.frame;
      n.raw = run[j - lo];
      if (!contrast) {
        n.cost = n.raw;
        continue;
      }
      if (j != last_j) {
        const std::int64_t wlo = std::max<std::int64_t>(0, j - half);
        const std::int64_t whi = std::min<std::int64_t>(len - 1, j + half);
        last_cost = local_contrast(run + (wlo - lo), static_cast<std::size_t>(whi - wlo + 1),
                                   static_cast<std::size_t>(j - wlo), contrast_floor,
                                   config_.contrast_leave_one_out);
        last_j = j;
      }
      n.cost = last_cost;
    }
    i = e;
  }
  evaluations_ = cached_costs_.size();
}

// Equal incoming values (common when hidden parents all carry m): the parent whose own node
// cost was lower, then the lower (sequence, frame, state) - the exact search's rule too.
bool LazySearch::better_parent(const Node& a, const Node& b) {
  if (a.cost != b.cost) return a.cost < b.cost;
  if (a.ref != b.ref) return a.ref < b.ref;
  return a.state < b.state;
}

LazySearch::Backfill LazySearch::backfill(const QueryHistory& history, FrameRef c,
                                          std::uint16_t state, float reloc, float cap) {
  // The candidate's path at its (phase-0) speed a/b, traced back: at age k (query t = -k)
  // it stood at frame c + n a + floor(r a / b), t = n b + r, 0 <= r < b. Each past node is
  // costed as the search would have costed it then (local contrast with that query's
  // floor, the hidden clamp; before the sequence's first frame, hidden). The path joins
  // the best node of some past query by a relocalization edge (relocalization cost plus
  // junction_): of the junctions 1 .. relocalization_trace + 1 queries back, the cheapest - the path
  // with one relocalization edge that the candidate's frame and speed can best have had.
  Backfill b;
  const Speed v = states_.speed(state);
  const bool contrast = config_.normalisation == CostNormalisation::LocalContrast;
  const std::int64_t half = contrast ? config_.normalisation_window / 2 : 0;
  const std::int64_t len = layout_.sequence_length(c.sequence);
  const float m = config_.non_match_cost;
  const float d = config_.decay;
  const float w = 1.0f - 1.0f / static_cast<float>(config_.margin_window);
  const std::uint32_t window = static_cast<std::uint32_t>(config_.lost_window);
  const std::uint32_t wmask = window >= 32 ? ~0u : ((1u << window) - 1u);
  const std::size_t ages =
      std::min({config_.relocalization_trace, history.depth(), past_.size()});
  float inc = 0, rec = 0, dk = 1.0f, wk = 1.0f;
  std::uint32_t bits = 0;
  bool have = false;
  // The path traced over ages 1 .. k, joined to the best node k + 1 queries back (or, when
  // the stream has no query there, started at the source).
  auto consider = [&](std::size_t k) {
    float total = inc, recent = rec;
    std::uint32_t hist = bits;
    std::size_t hist_len = k;
    if (k < past_.size()) {
      const Past& j = past_[k];
      total += dk * (reloc + d * (j.acc + junction_));
      // Its recent cost before the junction: that of the best path elsewhere then (a path
      // elsewhere is as good as the paths elsewhere were known to be, neither borrowing the
      // head's evidence nor starting from nothing against paths with long histories).
      recent += wk * (reloc + w * j.elsewhere);
      hist |= k >= 32 ? 0u : j.hist << k;
      hist_len += j.hist_len;
    }
    if (have && !(total < b.incoming)) return;
    have = true;
    b.incoming = total;
    b.recent_in = recent;
    b.hist_in = hist & wmask;
    b.hist_len_in = static_cast<std::uint8_t>(std::min<std::size_t>(hist_len, window));
    b.traced = k;
  };
  consider(0);
  // The trace stops where no deeper junction can beat the best one so far. A traced node's
  // part of the incoming cost is at least `floor_e`: its local contrast is at least
  // -sqrt(n - 1) for a window of n values (one value below n - 1 equal ones; left out, the
  // clamp -kLeaveOneOutBound sqrt(n - 1)), a hidden node's is m. So past age k, the junction
  // at k' > k costs at least
  //   inc_k - floor_e S_k + (floor_e S_k' + d^k' (reloc + d (acc_k' + junction_)))
  // with S_k = d + ... + d^k; the last term's minimum over k' > k is taken once, backwards.
  // A wrong candidate's trace (costs about 0 against the head's -2 to -3 a query) stops after
  // a few ages; the answer is the same as the whole trace's (the bound is a true bound, and
  // a deeper junction is taken only when strictly cheaper). The same bound against `cap`
  // stops a trace that cannot displace the node already at its frame and speed (a candidate
  // on the head's own path: its relocalization cost and junction are never paid back), and
  // the candidate is then left out, as relax() would leave it out.
  // Written by hand: nothing in a library bounds this trace.
  const bool bounded = contrast && trace_bound_;
  if (bounded) {
    const double floor_e =
        std::min(-(config_.contrast_leave_one_out ? kLeaveOneOutBound : 1.0) *
                     std::sqrt(2.0 * static_cast<double>(half)),
                 static_cast<double>(m));
    bound_.assign(ages + 2, INFINITY);
    double dkk = 1, sk = 0;
    std::vector<double>& term = bound_;
    for (std::size_t k = 1; k <= ages; ++k) {
      dkk *= d;
      sk += dkk;
      const double join =
          k < past_.size() ? dkk * (reloc + d * (static_cast<double>(past_[k].acc) + junction_))
                           : 0.0;
      term[k] = floor_e * sk + join;
    }
    for (std::size_t k = ages; k >= 1; --k) term[k] = std::min(term[k], term[k + 1]);
    bound_floor_e_ = floor_e;
  }
  double sk = 0, dkd = 1;
  for (std::size_t k = 1; k <= ages; ++k) {
    if (bounded) {
      // Past age k - 1: the best any junction at k - 1 < k' <= ages can give, with a slack
      // for float rounding of the running sums.
      const double lb = static_cast<double>(inc) - bound_floor_e_ * sk + bound_[k];
      const double best = static_cast<double>(std::min(b.incoming, cap));
      const double slack = 1e-4 * (std::abs(lb) + std::abs(best) + 1.0);
      if (lb > best + slack) {
        b.beaten = b.incoming > cap;
        break;
      }
    }
    const std::int64_t t = -static_cast<std::int64_t>(k);
    const std::int64_t n = (t - (v.den - 1)) / v.den;  // floor(t / b) for t < 0
    const std::int64_t r = t - n * v.den;
    const std::int64_t pos = static_cast<std::int64_t>(c.frame) + n * v.num + (r * v.num) / v.den;
    float e = m + 1.0f;  // before the sequence's first frame: hidden
    if (pos >= 0 && pos < len) {
      const std::int64_t lo = std::max<std::int64_t>(0, pos - half);
      const std::int64_t hi = std::min<std::int64_t>(len - 1, pos + half);
      window_.resize(static_cast<std::size_t>(hi - lo + 1));
      history.past(k).costs(c.sequence, static_cast<std::uint32_t>(lo),
                            static_cast<std::uint32_t>(window_.size()), window_.data());
      b.evaluations += window_.size();
      for (std::size_t i = 0; i < window_.size(); ++i)
        if (!std::isfinite(window_[i]))
          throw Error("search: the cost source gave a non-finite cost for sequence " +
                      std::to_string(c.sequence) + ", frame " + std::to_string(lo + i) + " (" +
                      std::to_string(k) + " queries back)");
      e = contrast ? local_contrast(window_.data(), window_.size(),
                                    static_cast<std::size_t>(pos - lo), past_[k - 1].floor,
                                    config_.contrast_leave_one_out)
                   : window_[static_cast<std::size_t>(pos - lo)];
    }
    const bool hidden = e > m;
    dk *= d;
    dkd *= d;
    sk += dkd;
    wk *= w;
    inc += dk * (hidden ? m : e);
    rec += wk * (hidden ? m : e);
    if (hidden) bits |= 1u << std::min<std::size_t>(k - 1, 31);
    consider(k);
  }
  return b;
}

QueryAnswer LazySearch::step(const QueryCosts& costs, const std::vector<FrameRef>& candidates,
                             const QueryHistory* history) {
  const bool use_candidates = needs_candidates();
  const bool traced = history != nullptr && config_.relocalization_trace > 0;
  std::size_t backfill_evaluations = 0;
  child_index_.clear();
  children_.clear();
  evaluations_ = 0;

  const float sigma = sigma_;
  const float margin = sigma * (1.0f / config_.expansion_rate - 1.0f);
  Row* prev = rows_.empty() ? nullptr : &rows_.back();

  auto relax = [&](FrameRef ref, std::uint16_t state, float incoming, float trans,
                   std::uint32_t parent, bool candidate, const Backfill* bf = nullptr) {
    bool inserted = false;
    const std::uint32_t idx =
        child_index_.insert(ref, static_cast<std::uint32_t>(children_.size()), &inserted, state);
    // A candidate starts its grace period; a child inherits what is left of its parent's.
    const std::uint8_t grace =
        candidate ? kCandidateGrace
                  : (parent != kNone && prev->nodes[parent].grace > 0
                         ? static_cast<std::uint8_t>(prev->nodes[parent].grace - 1)
                         : std::uint8_t{0});
    // A traced candidate's path holds its own evidence of that many queries: that is its age.
    const std::uint8_t age =
        bf != nullptr ? static_cast<std::uint8_t>(std::min<std::size_t>(255, bf->traced))
        : candidate || parent == kNone
            ? std::uint8_t{0}
            : static_cast<std::uint8_t>(std::min(255, prev->nodes[parent].age + 1));
    if (inserted) {
      Node n;
      n.ref = ref;
      n.state = state;
      n.incoming = incoming;
      n.trans = trans;
      n.parent = parent;
      n.from_candidate = candidate;
      n.grace = grace;
      n.age = age;
      if (bf != nullptr) {
        n.backfilled = true;
        n.recent_in = bf->recent_in;
        n.hist_in = bf->hist_in;
        n.hist_len_in = bf->hist_len_in;
      }
      children_.push_back(n);
    } else if (incoming < children_[idx].incoming ||
               (incoming == children_[idx].incoming && parent != kNone &&
                children_[idx].parent != kNone &&
                better_parent(prev->nodes[parent], prev->nodes[children_[idx].parent]))) {
      children_[idx].incoming = incoming;
      children_[idx].trans = trans;
      children_[idx].parent = parent;
      children_[idx].from_candidate = candidate;
      children_[idx].grace = grace;
      children_[idx].age = age;
      children_[idx].backfilled = bf != nullptr;
      if (bf != nullptr) {
        children_[idx].recent_in = bf->recent_in;
        children_[idx].hist_in = bf->hist_in;
        children_[idx].hist_len_in = bf->hist_len_in;
      }
    }
  };

  if (prev != nullptr) {
    const float best_acc = prev->nodes[prev->best].acc;
    for (std::uint32_t pi = 0; pi < prev->nodes.size(); ++pi) {
      const Node& p = prev->nodes[pi];
      if (p.acc > best_acc + margin) continue;  // not worth expanding
      const float base = config_.decay * p.acc;
      for_each_transition(layout_, states_, config_, sigma, p.ref, p.state,
                          [&](FrameRef to, std::uint16_t state, float trans) {
                            relax(to, state, base + trans, trans, pi, false);
                          });
    }
  }
  // The background sample; measured before the candidates when they may stand out.
  Background bg;
  bool have_bg = false;
  std::size_t standout_evaluations = 0;
  if (use_candidates) {
    if (config_.standout_entry) {
      bg = background_.measure(costs);
      have_bg = true;
    }
    // While the best path is lost its costs say nothing: a candidate then enters at no
    // extra cost. While it is not lost, the relocalization cost keeps a single strong
    // false match from hijacking a good path.
    const bool lost = prev != nullptr && is_lost(prev->nodes[prev->best]);
    const float reloc_all = lost ? 0.0f : config_.relocalization_cost * sigma;
    // Lost, recently lost or starting: the query may run at any speed, and a candidate's path
    // starts at each. Periodic candidates beside a path that is not lost start at its speed
    // and at speed 1:
    // a candidate at every speed every few queries gives false paths nine chances each
    // (measured on Nordland: 0.98 -> 0.89 at speed 1).
    // Traced candidates come at every speed (a wrong speed's trace is weak) unless the head
    // is sure (a margin of twice the confidence centre): then, as untraced ones, at speed 1,
    // the head's speed and its neighbours, and one more speed in turn (half the tracing).
    const bool sure = prev != nullptr && prev->margin >= 2 * config_.confidence_center;
    const bool any_speed =
        prev == nullptr || lost || since_lost_ < static_cast<std::size_t>(config_.lost_window) ||
        (traced && history->depth() > 0 && !sure);
    std::vector<std::uint16_t>& entry_states = entry_scratch_;
    if (any_speed) {
      entry_states = states_.entries();
    } else {
      // The head's speed and its neighbours in the list, and speed 1.
      const std::size_t v = states_.speed_index(prev->nodes[prev->best].state);
      entry_states.assign(1, states_.start());
      const auto& all = states_.entries();
      for (std::size_t k = v == 0 ? 0 : v - 1; k <= std::min(v + 1, all.size() - 1); ++k)
        if (all[k] != states_.start()) entry_states.push_back(all[k]);
      // And one more speed in turn, so that every speed is tried every few schedules: a path
      // that is not lost but follows the wrong speed still meets the right one.
      const std::size_t interval = std::max<std::size_t>(1, config_.relocalization_interval);
      const std::uint16_t turn = all[(next_query_ / interval) % all.size()];
      if (std::find(entry_states.begin(), entry_states.end(), turn) == entry_states.end())
        entry_states.push_back(turn);
    }
    for (const FrameRef& c : candidates) {
      if (c.sequence >= layout_.sequence_count() || c.frame >= layout_.sequence_length(c.sequence))
        throw Error("search: relocalization candidate (sequence " + std::to_string(c.sequence) +
                    ", frame " + std::to_string(c.frame) + ") is not in the map");
      // A candidate that fits like the stream's own sure answers enters free, away from the
      // head's place (beside it, a free entry would replace the head's own path by a young
      // one, and the margin with it).
      float reloc = reloc_all;
      if (config_.standout_entry && reloc > 0 && prev != nullptr &&
          distinct_place(layout_, prev->nodes[prev->best].ref, c, config_.distinct_radius)) {
        ++standout_evaluations;
        if (off_map_.stands_out(costs.cost(c.sequence, c.frame), bg, map_frames_, config_))
          reloc = 0.0f;
      }
      for (const std::uint16_t st : entry_states) {
        const float ec = config_.speed_entry_cost * sigma *
                         static_cast<float>(states_.changes_from_one(st));
        if (prev != nullptr && traced && history->depth() > 0) {
          // Not lost: the candidate's path elsewhere starts behind the head by the margin that
          // paths elsewhere are known to be behind it, at most the expansion margin (a path
          // pruned from the search was at least that far behind). Lost: level with it.
          junction_ = lost ? 0.0f : std::min(std::max(prev->margin, 0.0f) * sigma, margin);
          const std::uint32_t there = child_index_.find(c, st);
          const float cap =
              there == detail::FrameTable::kMissing ? INFINITY : children_[there].incoming - ec;
          const Backfill bf = backfill(*history, c, st, reloc, cap);
          backfill_evaluations += bf.evaluations;
          if (bf.beaten) continue;
          Backfill entered = bf;
          entered.incoming += ec;
          entered.recent_in += ec;
          relax(c, st, entered.incoming, reloc + ec, prev->best, true, &entered);
        } else if (prev != nullptr)
          relax(c, st, config_.decay * prev->nodes[prev->best].acc + reloc + ec, reloc + ec,
                prev->best, true);
        else
          relax(c, st, ec, ec, kNone, true);
      }
    }
  }

  QueryAnswer answer;
  answer.query = next_query_;
  answer.used_candidates = use_candidates;
  if (children_.empty()) {
    // Nothing to stand on yet (no candidates for a first query): no answer, try again.
    ++next_query_;
    answer.lost = true;
    return answer;
  }

  if (!have_bg) bg = background_.measure(costs);
  const double contrast_floor = config_.contrast_floor * bg.spread;
  cost_children(costs, contrast_floor);
  const float m = config_.non_match_cost;
  const std::uint32_t window = static_cast<std::uint32_t>(config_.lost_window);
  const std::uint32_t wmask = window >= 32 ? ~0u : ((1u << window) - 1u);
  const float keep_recent = 1.0f - 1.0f / static_cast<float>(config_.margin_window);
  float far_best = INFINITY;  // the lowest recent cost of an established path elsewhere
  for (Node& c : children_) {
    const bool hidden = c.cost > m;
    c.acc = c.incoming + (hidden ? m : c.cost);
    c.real = !hidden;
    if (c.backfilled) {
      c.recent = (hidden ? m : c.cost) + c.recent_in;
      c.hist = ((c.hist_in << 1) | (c.real ? 0u : 1u)) & wmask;
      c.hist_len = static_cast<std::uint8_t>(std::min<std::uint32_t>(c.hist_len_in + 1u, window));
      continue;
    }
    c.recent = (hidden ? m : c.cost) + c.trans +
               (c.parent != kNone ? keep_recent * prev->nodes[c.parent].recent : 0.0f);
    if (c.parent != kNone) {
      const Node& p = prev->nodes[c.parent];
      c.hist = ((p.hist << 1) | (c.real ? 0u : 1u)) & wmask;
      c.hist_len = static_cast<std::uint8_t>(std::min<std::uint32_t>(p.hist_len + 1u, window));
    } else {
      c.hist = c.real ? 0u : 1u;
      c.hist_len = 1;
    }
  }
  if (!sigma_known_ && cached_costs_.size() >= 2) {
    // Raw costs with no given spread: estimate it from what this row evaluated.
    double sum = 0, ss = 0;
    for (float v : cached_costs_) sum += v;
    const double mean = sum / static_cast<double>(cached_costs_.size());
    for (float v : cached_costs_) ss += (v - mean) * (v - mean);
    const double sd = std::sqrt(ss / static_cast<double>(cached_costs_.size()));
    if (sd > 0) {
      sigma_ = next_query_ == 0 || sigma_ <= 0 ? static_cast<float>(sd)
                                               : 0.95f * sigma_ + 0.05f * static_cast<float>(sd);
    }
  }

  // Keep the nodes worth expanding next time (within the margin of the best), at most
  // max_nodes of them; order by cost then frame so ties break the same way every run.
  auto better = [&](std::uint32_t a, std::uint32_t b) {
    const Node& x = children_[a];
    const Node& y = children_[b];
    if (x.acc != y.acc) return x.acc < y.acc;
    // Equal accumulated costs are common among hidden nodes (each enters with m): the
    // unclamped node cost still says which is more alike, so it decides before the frame.
    if (x.cost != y.cost) return x.cost < y.cost;
    // A path that goes on before a candidate's new one at the same cost.
    if (x.from_candidate != y.from_candidate) return !x.from_candidate;
    if (x.ref.sequence != y.ref.sequence) return x.ref.sequence < y.ref.sequence;
    if (x.ref.frame != y.ref.frame) return x.ref.frame < y.ref.frame;
    return x.state < y.state;
  };
  std::uint32_t best = 0;
  for (std::uint32_t k = 1; k < children_.size(); ++k)
    if (better(k, best)) best = k;
  const float keep_below = children_[best].acc + margin;
  order_.clear();
  for (std::uint32_t k = 0; k < children_.size(); ++k)
    if (children_[k].acc <= keep_below) order_.push_back(k);
  std::sort(order_.begin(), order_.end(), better);
  if (config_.hypothesis_radius > 0 || order_.size() > config_.max_nodes) {
    // Keep distinct hypotheses: a node within hypothesis_radius frames of a better kept
    // node of its sequence is the same hypothesis slightly shifted (the better one's
    // fan-out reaches its frames next query), so it does not take one of the max_nodes
    // places that a different hypothesis - a path elsewhere in the map - needs.
    const std::int64_t r = config_.hypothesis_radius;
    kept_index_.clear();
    std::size_t out = 0;
    auto keep = [&](std::size_t k) {
      const FrameRef ref = children_[order_[k]].ref;
      if (r > 0 && kept_index_.find(ref) != detail::FrameTable::kMissing) return false;
      order_[out++] = order_[k];
      if (r > 0) {
        const std::int64_t len = layout_.sequence_length(ref.sequence);
        bool inserted = false;
        for (std::int64_t f = std::max<std::int64_t>(0, ref.frame - r);
             f <= std::min<std::int64_t>(len - 1, ref.frame + r); ++f)
          kept_index_.insert(FrameRef{ref.sequence, static_cast<std::uint32_t>(f)}, 0, &inserted);
      }
      return true;
    };
    std::size_t k = 0;
    for (; k < order_.size() && out < config_.max_nodes; ++k) keep(k);
    // Beyond the cap, up to relocalization_candidates hypotheses born of a recent candidate
    // (in their grace period): a candidate enters relocalization_cost above the best path
    // and needs some queries of better costs to overtake it, while the best path's own
    // fan-out would fill the cap at once. Measured on Nordland (LDB 256): without this the
    // lazy search collapsed to accuracy 0 at m = -0.21 (exact search 0.82).
    std::size_t extra = 0;
    for (; k < order_.size() && extra < config_.relocalization_candidates; ++k)
      if (children_[order_[k]].grace > 0 && keep(k)) ++extra;
    order_.resize(out);
  }

  Row row;
  row.query = next_query_;
  if (!spare_.empty()) {
    row.nodes.swap(spare_.back());
    spare_.pop_back();
    row.nodes.clear();
  }
  row.nodes.reserve(order_.size());
  for (std::uint32_t k : order_) {
    Node n = children_[k];
    n.refs = 1;  // in the newest row
    if (n.parent != kNone) prev->nodes[n.parent].refs++;
    row.nodes.push_back(n);
  }
  row.live = row.nodes.size();
  row.best = 0;  // sorted: the best comes first
  {
    // The on-map margin: the best path's recent cost against the lowest of an established
    // path elsewhere.
    const Node& head = row.nodes[0];
    far_best = INFINITY;
    for (std::size_t k = 1; k < row.nodes.size(); ++k) {
      const Node& n = row.nodes[k];
      if (n.age < kEstablishedAge || !(n.recent < far_best)) continue;
      if (distinct_place(layout_, head.ref, n.ref, config_.distinct_radius)) far_best = n.recent;
    }
    if (std::isinf(far_best)) {
      // No established path elsewhere. When the head's own path is established, every path
      // elsewhere fell behind by more than the search keeps: an infinite margin. Otherwise
      // (the start, or candidates have replaced every path) the previous query's margin
      // (young_head_margin: an infinite one counts as 0 with the off-map decision).
      row.margin = head.age >= kEstablishedAge ? INFINITY
                   : prev != nullptr ? young_head_margin(prev->margin, config_)
                                     : 0.0f;
    } else {
      row.margin = (far_best - head.recent) / sigma;
    }
    // The off-map rule (OffMapRule, both searches): the fit chart's cap, then "no match"
    // under the threshold once the stream had a first clear fix. The capped margin is the
    // row's: a young head inherits it and a traced candidate's junction is measured by it,
    // the last query's belief in the head's lead. (Both with the uncapped path margin
    // instead, as a review proposed: the candidates of an off-map stretch that the chart had
    // hidden came back real, a matrix at speeds 0.5-2 hid 151 of its 200 off-map queries
    // instead of 184; the weak-stretch cases the same.)
    const OffMapRule::Decision d = off_map_.decide(row.margin, head.raw, bg, head.real, config_);
    row.margin = d.margin;
    row.off = d.off;
  }
  if (prev != nullptr) {
    const std::size_t prev_index = rows_.size() - 1;
    for (std::uint32_t pi = 0; pi < prev->nodes.size(); ++pi) {
      Node& p = prev->nodes[pi];
      if (p.refs == 0) continue;
      if (--p.refs == 0) release(prev_index, pi);
    }
  }
  rows_.push_back(std::move(row));
  commit_rows();

  const Row& last = rows_.back();
  const Node& head = last.nodes[last.best];
  answer.has_node = true;
  answer.match = head.ref;
  answer.real = head.real && !last.off;
  answer.cost = head.cost;
  answer.raw_cost = head.raw;
  answer.accumulated = head.acc;
  answer.margin = last.margin;
  answer.speed = states_.speed(head.state);
  {
    const float on = on_map_confidence(last.margin, config_);
    answer.confidence = answer.real ? on : 1.0f - on;
  }
  last_confidence_ = answer.confidence;
  last_real_ = answer.real;
  {
    const float c = std::min(head.cost, config_.non_match_cost);
    if (head_samples_ == 0) {
      head_short_ = head_long_ = c;
    } else {
      head_short_ += 0.25f * (c - head_short_);
      head_long_ += (c - head_long_) / 64.0f;
    }
    ++head_samples_;
    // One poor query lifts the short average by a quarter of its gap to the long one, at
    // most a quarter of (m - long average); the rise must pass that to count. On Nordland
    // that is about a sigma; a track of clean matches (left-out contrast, down to -8) lies
    // farther under m.
    const float limit = std::max(sigma_, 0.25f * (config_.non_match_cost - head_long_));
    rise_run_ = head_short_ - head_long_ > limit ? rise_run_ + 1 : 0;
  }
  answer.lost = is_lost(head);
  answer.relocalized = was_lost_ && !answer.lost;
  answer.evaluations =
      evaluations_ + background_.size() + backfill_evaluations + standout_evaluations;
  answer.nodes = last.nodes.size();
  past_.push_front(Past{head.acc, head.recent, head.hist, head.hist_len, contrast_floor,
                        std::isfinite(far_best) ? far_best : 0.0f});
  if (past_.size() > config_.relocalization_trace + 1) past_.pop_back();
  was_lost_ = answer.lost;
  since_lost_ = answer.lost ? 0 : since_lost_ + 1;
  ++next_query_;
  return answer;
}

void LazySearch::release(std::size_t row_index, std::uint32_t node) {
  // Node `node` of rows_[row_index] has no live descendants left: free it, and its
  // ancestors that it was the last live child of.
  while (true) {
    Row& row = rows_[row_index];
    row.live--;
    const std::uint32_t parent = row.nodes[node].parent;
    if (parent == kNone || row_index == 0) return;
    Node& p = rows_[row_index - 1].nodes[parent];
    if (--p.refs != 0) return;
    --row_index;
    node = parent;
  }
}

PathEntry LazySearch::entry(const Row& row, const Node& n) const {
  PathEntry e;
  e.query = row.query;
  e.match = n.ref;
  e.real = n.real && !row.off;
  e.cost = n.cost;
  e.raw_cost = n.raw;
  const float on = on_map_confidence(row.margin, config_);
  e.confidence = e.real ? on : 1.0f - on;
  return e;
}

void LazySearch::emit(const Row& row, const Node& n) { committed_.push_back(entry(row, n)); }

void LazySearch::commit_rows() {
  auto pop_front = [&] {
    spare_.push_back(std::move(rows_.front().nodes));
    rows_.pop_front();
    for (Node& n : rows_.front().nodes) n.parent = kNone;  // their parents are committed
  };
  while (rows_.size() >= 2 && rows_.front().live <= 1) {
    const Row& front = rows_.front();
    for (const Node& n : front.nodes) {
      if (n.refs > 0) {
        emit(front, n);
        break;
      }
    }
    pop_front();
  }
  while (rows_.size() > config_.max_lag) {
    // Hypotheses have disagreed for max_lag rows: commit the oldest row along the current
    // best path (a walk of max_lag steps, only while this goes on).
    std::uint32_t idx = rows_.back().best;
    std::size_t r = rows_.size() - 1;
    while (r > 0 && rows_[r].nodes[idx].parent != kNone) {
      idx = rows_[r].nodes[idx].parent;
      --r;
    }
    const Row& front = rows_.front();
    if (r == 0) {
      emit(front, front.nodes[idx]);
    } else {
      // The best path began after the front row (a relocalization from the source):
      // commit the front row's cheapest live node.
      for (const Node& n : front.nodes)
        if (n.refs > 0) {
          emit(front, n);
          break;
        }
    }
    pop_front();
  }
}

std::vector<PathEntry> LazySearch::take_committed() {
  std::vector<PathEntry> out;
  out.swap(committed_);
  return out;
}

std::vector<PathEntry> LazySearch::finish() {
  std::vector<PathEntry> tail;
  if (!rows_.empty()) {
    std::uint32_t idx = rows_.back().best;
    std::size_t r = rows_.size() - 1;
    while (true) {
      const Row& row = rows_[r];
      const Node& n = row.nodes[idx];
      tail.push_back(entry(row, n));
      if (r == 0 || n.parent == kNone) break;
      idx = n.parent;
      --r;
    }
    std::reverse(tail.begin(), tail.end());
    for (auto& row : rows_) spare_.push_back(std::move(row.nodes));
    rows_.clear();
  }
  std::vector<PathEntry> out = take_committed();
  out.insert(out.end(), tail.begin(), tail.end());
  past_.clear();
  was_lost_ = true;
  since_lost_ = 0;
  // The gate's averages start again with the next stream (their warm-up included).
  head_short_ = head_long_ = 0;
  off_map_.reset();  // the fit chart and the first fix
  head_samples_ = 0;
  rise_run_ = 0;
  last_confidence_ = 0;
  last_real_ = true;
  return out;
}

std::size_t LazySearch::live_nodes() const {
  std::size_t n = 0;
  for (const auto& r : rows_) n += r.live;
  return n;
}

void LazySearch::ranked(std::size_t k, std::vector<Hypothesis>& out) const {
  out.clear();
  if (rows_.empty()) return;
  for (const Node& n : rows_.back().nodes) out.push_back({n.ref, n.acc, n.cost});
  rank_hypotheses(k, out);
}

void rank_hypotheses(std::size_t k, std::vector<Hypothesis>& h) {
  auto before = [](const Hypothesis& a, const Hypothesis& b) {
    if (a.accumulated != b.accumulated) return a.accumulated < b.accumulated;
    if (a.cost != b.cost) return a.cost < b.cost;
    return a.ref < b.ref;
  };
  // A frame may hold several speed states: it is ranked once, by its best.
  std::sort(h.begin(), h.end(), before);
  std::size_t out = 0;
  for (std::size_t i = 0; i < h.size() && out < k; ++i) {
    bool seen = false;
    for (std::size_t j = 0; j < out && !seen; ++j) seen = h[j].ref == h[i].ref;
    if (!seen) h[out++] = h[i];
  }
  h.resize(out);
}

}  // namespace seqloc
