#include "graph/speed_model.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "io/error.hpp"

namespace seqloc {

namespace {
// floor((r + 1) a / b) - floor(r a / b): the frames a path at speed a/b advances when its
// phase goes from r to r + 1 (over a period of b queries it advances a frames).
int expected_step(Speed s, int r) {
  return static_cast<int>((static_cast<long>(r + 1) * s.num) / s.den -
                          (static_cast<long>(r) * s.num) / s.den);
}
}  // namespace

SpeedStates::SpeedStates(const std::vector<Speed>& speeds) : speeds_(speeds) {
  // States are numbered from the speeds nearest 1 outwards (|log speed|, the slower first):
  // both searches break exact ties by the lower state, so equal paths (the first query,
  // identical frames) go at speed 1 rather than at the slowest speed.
  std::vector<std::size_t> order(speeds_.size());
  for (std::size_t v = 0; v < order.size(); ++v) order[v] = v;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double la = std::abs(std::log(speeds_[a].value()));
    const double lb = std::abs(std::log(speeds_[b].value()));
    if (std::abs(la - lb) > 1e-12) return la < lb;
    return a < b;
  });
  std::vector<std::uint16_t> first(speeds_.size());
  for (std::size_t v : order) {
    first[v] = static_cast<std::uint16_t>(speed_of_.size());
    for (int r = 0; r < speeds_[v].den; ++r) {
      speed_of_.push_back(static_cast<std::uint16_t>(v));
      phase_of_.push_back(static_cast<std::uint16_t>(r));
    }
    if (speeds_[v].num == 1 && speeds_[v].den == 1) start_ = first[v];
  }
  for (std::size_t v = 0; v < speeds_.size(); ++v) entries_.push_back(first[v]);
  if (speed_of_.empty()) throw Error("speed states: no speeds");
  moves_.resize(3 * speed_of_.size());
  move_count_.assign(speed_of_.size(), 0);
  for (std::size_t s = 0; s < speed_of_.size(); ++s) {
    const int v = speed_of_[s];
    const int r = phase_of_[s];
    for (int dv = -1; dv <= 1; ++dv) {
      const int v2 = v + dv;
      if (v2 < 0 || v2 >= static_cast<int>(speeds_.size())) continue;
      const Speed sp = speeds_[static_cast<std::size_t>(v2)];
      // The same place within the period, in the new speed's phases.
      const int r2 = dv == 0 ? r : (r * sp.den) / speeds_[static_cast<std::size_t>(v)].den;
      Move m;
      m.step = expected_step(sp, r2);
      m.state = static_cast<std::uint16_t>(first[static_cast<std::size_t>(v2)] + (r2 + 1) % sp.den);
      m.changed = dv != 0;
      moves_[3 * s + move_count_[s]++] = m;
    }
  }
}

BackgroundSample::BackgroundSample(const ReferenceLayout& layout, std::size_t count) {
  std::vector<std::size_t> first;
  std::size_t total = 0;
  for (std::uint32_t t = 0; t < layout.sequence_count(); ++t) {
    first.push_back(total);
    total += layout.sequence_length(t);
  }
  if (count == 0 || total == 0) return;
  const std::size_t n = std::min(count, total);
  std::uint32_t t = 0;
  for (std::size_t k = 0; k < n; ++k) {
    // Evenly spread: global frame floor((k + 1/2) * total / n).
    const std::size_t g = static_cast<std::size_t>(
        (static_cast<double>(k) + 0.5) * static_cast<double>(total) / static_cast<double>(n));
    while (t + 1 < first.size() && first[t + 1] <= g) ++t;
    frames_.push_back(FrameRef{t, static_cast<std::uint32_t>(g - first[t])});
  }
}

Background BackgroundSample::measure(const QueryCosts& costs) const {
  Background b;
  if (frames_.empty()) return b;
  std::vector<double>& v = values_;
  v.resize(frames_.size());
  for (std::size_t k = 0; k < frames_.size(); ++k) {
    const float c = costs.cost(frames_[k].sequence, frames_[k].frame);
    if (!std::isfinite(c))
      throw Error("search: the cost source gave a non-finite cost for sequence " +
                  std::to_string(frames_[k].sequence) + ", frame " +
                  std::to_string(frames_[k].frame));
    v[k] = c;
  }
  // The median and the median absolute deviation (std::nth_element: 64 values).
  auto median = [](std::vector<double>& x) {
    const std::size_t h = x.size() / 2;
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(h), x.end());
    const double upper = x[h];
    if (x.size() % 2 == 1) return upper;
    return 0.5 * (upper + *std::max_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(h)));
  };
  sorted_ = v;
  const double med = median(sorted_);
  for (std::size_t k = 0; k < v.size(); ++k) sorted_[k] = std::abs(v[k] - med);
  // With a MAD of 0 (most samples alike) nothing is left out: low = med, and only costs
  // under the median would go - so then keep them all.
  const double mad = median(sorted_);
  const double low = mad > 0 ? med - kOutlier * 1.4826 * mad : -INFINITY;
  double sum = 0, ss = 0, n = 0;
  for (double c : v)
    if (!(c < low)) sum += c, n += 1;
  b.mean = sum / n;
  for (double c : v)
    if (!(c < low)) ss += (c - b.mean) * (c - b.mean);
  b.spread = n > 1 ? std::sqrt(ss / n) : 0.0;
  return b;
}

void FitChart::add(float raw, const Background& bg) {
  fresh_ = bg.valid();
  if (!fresh_) return;
  const float z =
      std::clamp(static_cast<float>((raw - bg.mean) / bg.spread), -kMaxZ, kMaxZ);
  query_z_ = z;
  z_ = valid_ ? z_ + 0.25f * (z - z_) : z;
  valid_ = true;
}

float FitChart::margin(float off_map_margin) const {
  if (!fresh_ || n_ < kMinSamples) return INFINITY;
  const double spread = std::max(std::sqrt(m2_ / n_), kMinSpread);
  // The average's deviation, but no more than this query's own: after one poor query (a
  // blurred frame) the average stays beyond the limit for 4-5 queries whose own fit is back
  // on the map's, and those were answered "no match" with confidence 1 on a clean world
  // (TheFitChartForgivesOnePoorQuery). A drive that left the map is beyond it in both.
  const double deviation = std::min(static_cast<double>(z_) - mean_,
                                    static_cast<double>(query_z_) - mean_) / spread;
  // Within kLimit - 1 spreads the chart says nothing (an infinite margin): the ordinary
  // wobble of the fit would otherwise rank the sure answers by it, which it cannot do
  // (exact search on Nordland: R@100%P 0.87 -> 0.73).
  if (deviation < kLimit - 1) return INFINITY;
  return static_cast<float>(off_map_margin * (1.0 + kLimit - deviation));
}

double FitChart::standout_z(std::size_t frames) const {
  if (n_ < kMinSamples || frames < 2) return -INFINITY;
  const double spread = std::max(std::sqrt(m2_ / n_), kMinSpread);
  const double limit = mean_ + kStandoutLimit * spread;
  const double chance = -std::sqrt(2.0 * std::log(static_cast<double>(frames)));
  return limit < chance ? limit : -INFINITY;
}

double OffMapRule::standout_limit(std::size_t frames, const SearchConfig& config) const {
  return config.standout_entry ? fit_.standout_z(frames) : -INFINITY;
}

bool OffMapRule::stands_out(float raw, const Background& bg, double limit) {
  if (std::isinf(limit) || !bg.valid()) return false;
  return (static_cast<double>(raw) - bg.mean) / bg.spread <= limit;
}

bool OffMapRule::stands_out(float raw, const Background& bg, std::size_t frames,
                            const SearchConfig& config) const {
  return stands_out(raw, bg, standout_limit(frames, config));
}

void FitChart::learn() {
  if (!fresh_) return;
  // Welford's running mean and variance.
  n_ += 1;
  const double d = static_cast<double>(z_) - mean_;
  mean_ += d / n_;
  m2_ += d * (static_cast<double>(z_) - mean_);
}

float FitChart::decide(float path_margin, float raw, const Background& bg, bool real,
                       float threshold, std::size_t patience) {
  add(raw, bg);
  const float capped = std::min(path_margin, margin(threshold));
  const bool sure = capped >= 2 * threshold;
  doubt_ = real && !sure && path_margin >= 2 * threshold ? doubt_ + 1 : 0;
  if (doubt_ > patience) {
    n_ = mean_ = m2_ = 0;
    doubt_ = 0;
  }
  if (real && sure) learn();
  return capped;
}

OffMapRule::Decision OffMapRule::decide(float path_margin, float raw, const Background& bg,
                                        bool real, const SearchConfig& config) {
  const float threshold = config.off_map_margin;
  if (!(threshold > 0)) return Decision{path_margin, false};
  Decision d;
  d.margin = fit_.decide(path_margin, raw, bg, real, threshold,
                         static_cast<std::size_t>(config.margin_window));
  if (d.margin >= 2 * threshold) fixed_ = true;
  d.off = fixed_ && d.margin < threshold;
  return d;
}

float on_map_confidence(float margin, const SearchConfig& config) {
  if (std::isinf(margin)) return 1.0f;
  const double x = -static_cast<double>(config.confidence_slope) *
                   (static_cast<double>(margin) - config.confidence_center);
  return static_cast<float>(1.0 / (1.0 + std::exp(x)));
}

float young_head_margin(float previous, const SearchConfig& config) {
  return std::isinf(previous) && config.off_map_margin > 0 ? 0.0f : previous;
}

bool distinct_place(const ReferenceLayout& layout, FrameRef head, FrameRef ref, int radius) {
  auto near = [&](FrameRef a) {
    return a.sequence == ref.sequence &&
           std::abs(static_cast<long>(a.frame) - static_cast<long>(ref.frame)) <= radius;
  };
  if (near(head)) return false;
  for (FrameId c : layout.correspondences(head.sequence, head.frame))
    if (near(layout.ref(c))) return false;
  return true;
}

}  // namespace seqloc
