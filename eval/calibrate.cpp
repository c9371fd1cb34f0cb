#include "eval/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "eval/eval_baselines.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

MethodRun run_search(const Map& map, const DescriptorMatrix& queries, const LocalizerConfig& c,
                     SweptSearch search) {
  return search == SweptSearch::Graph ? run_graph(map, queries, c) : run_exact(map, queries, c);
}

LocalizerConfig with_m(const LocalizerConfig& config, double m) {
  LocalizerConfig c = config;
  c.search.non_match_cost = static_cast<float>(m);
  return c;
}

std::vector<double> sorted_unique(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

// Share of `sorted` values <= x.
double cdf(const std::vector<double>& sorted, double x) {
  const auto n = std::upper_bound(sorted.begin(), sorted.end(), x) - sorted.begin();
  return static_cast<double>(n) / static_cast<double>(sorted.size());
}

void check_sample(const std::vector<double>& v, const char* what) {
  if (v.empty()) throw Error(std::string("calibrate: no ") + what + " head costs");
  for (double x : v)
    if (!std::isfinite(x)) throw Error(std::string("calibrate: a non-finite ") + what + " head cost");
}

}  // namespace

AccuracyCurve accuracy_over_m(const GroundTruth& truth, const LocalizerConfig& config,
                              const std::vector<double>& ms,
                              const std::function<MethodRun(const LocalizerConfig&)>& run,
                              const MethodRun* done, const std::function<void(std::size_t)>& on_run) {
  std::vector<AccuracyPoint> points;
  points.reserve(ms.size());
  const LocalizerConfig at_configured = with_m(config, config.search.non_match_cost);
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const LocalizerConfig c = with_m(config, ms[i]);
    const bool reuse = done && c.search.non_match_cost == at_configured.search.non_match_cost;
    points.push_back({ms[i], accuracy_counts(truth, reuse ? done->decided : run(c).decided)});
    if (on_run) on_run(i);
  }
  return make_accuracy_curve(std::move(points));
}

AccuracyCurve search_accuracy_over_m(const Map& map, const DescriptorMatrix& queries,
                                     const LocalizerConfig& config, const GroundTruth& truth,
                                     const std::vector<double>& ms, SweptSearch search,
                                     const std::function<void(std::size_t)>& on_run,
                                     const MethodRun* done) {
  return accuracy_over_m(
      truth, config, ms,
      [&](const LocalizerConfig& c) { return run_search(map, queries, c, search); }, done, on_run);
}

std::vector<double> m_grid(const std::vector<Answer>& scores, std::size_t points, double configured_m) {
  std::vector<double> ms = sweep_thresholds(scores, points);
  if (ms.size() > 1) {
    const double span = ms.back() - ms.front();
    ms.push_back(ms.back() + 0.25 * span);
    ms.push_back(ms.back() + 0.25 * span);
  }
  ms.push_back(configured_m);
  return ms;
}

TruthCalibration calibrate_with_truth(const Map& map, const DescriptorMatrix& queries,
                                      const LocalizerConfig& config, const GroundTruth& truth,
                                      const TruthCalibrationOptions& options,
                                      const std::function<void(std::size_t, std::size_t)>& progress) {
  if (options.points < 2) throw Error("calibrate: the grid needs at least 2 points");
  if (!(options.tolerance >= 0)) throw Error("calibrate: the tolerance must be >= 0");
  if (truth.queries() != queries.rows())
    throw Error("calibrate: the ground truth has " + std::to_string(truth.queries()) +
                " queries, the drive " + std::to_string(queries.rows()));
  const double m0 = config.search.non_match_cost;
  const MethodRun first = run_search(map, queries, config, options.search);
  const std::vector<double> coarse = sorted_unique(m_grid(first.best, options.points, m0));
  const std::size_t total = 1 + coarse.size() + options.refine_points;
  std::size_t done = 1;
  auto tick = [&](std::size_t) {
    ++done;
    if (progress) progress(done, total);
  };
  if (progress) progress(done, total);
  AccuracyCurve c =
      search_accuracy_over_m(map, queries, config, truth, coarse, options.search, tick, &first);

  // Refinement: evenly between the best point's neighbours on the coarse grid.
  std::vector<AccuracyPoint> all = c.points;
  if (options.refine_points > 0) {
    const std::size_t b = c.best;
    const double lo = b > 0 ? coarse[b - 1] : coarse[b];
    const double hi = b + 1 < coarse.size() ? coarse[b + 1] : coarse[b];
    std::vector<double> fine;
    for (std::size_t i = 1; i <= options.refine_points; ++i)
      fine.push_back(lo + (hi - lo) * static_cast<double>(i) / static_cast<double>(options.refine_points + 1));
    fine = sorted_unique(fine);
    fine.erase(std::remove_if(fine.begin(), fine.end(),
                              [&](double m) { return std::binary_search(coarse.begin(), coarse.end(), m); }),
               fine.end());
    const AccuracyCurve f = search_accuracy_over_m(map, queries, config, truth, fine, options.search, tick);
    all.insert(all.end(), f.points.begin(), f.points.end());
  }
  std::stable_sort(all.begin(), all.end(), [](const AccuracyPoint& a, const AccuracyPoint& b) { return a.m < b.m; });
  TruthCalibration t;
  t.runs = all.size();  // the configured m's point is the first run, not run again
  t.curve = make_accuracy_curve(std::move(all));
  t.range = good_m_range(t.curve, options.tolerance);
  t.tolerance = options.tolerance;
  t.configured_m = m0;
  for (const AccuracyPoint& p : t.curve.points)
    if (p.m == m0) t.configured_accuracy = p.counts.accuracy();
  return t;
}

BlindChoice choose_m_without_truth(const std::vector<double>& on, const std::vector<double>& off,
                                   double off_map_share) {
  check_sample(on, "on-map");
  check_sample(off, "off-map");
  if (!(off_map_share >= 0 && off_map_share <= 1))
    throw Error("calibrate: the off-map share must be in [0, 1]");
  const std::vector<double> son = sorted_unique(on), soff = sorted_unique(off);
  std::vector<double> a = on, b = off;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  std::vector<double> values = son;
  values.insert(values.end(), soff.begin(), soff.end());
  values = sorted_unique(std::move(values));
  // One point below every cost: nothing answered.
  const double below = values.front() - std::max(1.0, std::fabs(values.front())) * 1e-3;
  values.insert(values.begin(), below);
  BlindChoice ch;
  ch.off_map_share = off_map_share;
  {
    // Mann-Whitney by merging the two sorted samples: O((n + m) log) instead of n * m pairs.
    double wins = 0;
    std::size_t j = 0;
    for (double x : a) {
      while (j < b.size() && b[j] <= x) ++j;  // b[0..j) <= x
      const auto eq = std::upper_bound(b.begin(), b.end(), x) - std::lower_bound(b.begin(), b.end(), x);
      wins += static_cast<double>(b.size() - j) + 0.5 * static_cast<double>(eq);
    }
    ch.separation = wins / (static_cast<double>(a.size()) * static_cast<double>(b.size()));
  }
  for (double v : values) {
    BlindPoint p;
    p.m = v;
    p.answered_on = cdf(a, v);
    p.hidden_off = 1.0 - cdf(b, v);
    p.objective = (1 - off_map_share) * p.answered_on + off_map_share * p.hidden_off;
    ch.curve.push_back(p);
  }
  // Equal objectives made of different parts may differ in the last bit: ties within 1e-12.
  constexpr double kTie = 1e-12;
  std::size_t best = 0;
  for (std::size_t i = 1; i < ch.curve.size(); ++i)
    if (ch.curve[i].objective > ch.curve[best].objective + kTie) best = i;
  // J is constant from a cost up to (not including) the next one: the plateau of maximal
  // J runs from curve[best].m to the first later point whose J is lower.
  std::size_t last = best;
  while (last + 1 < ch.curve.size() && ch.curve[last + 1].objective >= ch.curve[best].objective - kTie) ++last;
  const double lo = ch.curve[best].m;
  const double hi = last + 1 < ch.curve.size()
                        ? ch.curve[last + 1].m
                        : ch.curve[last].m + std::max(1.0, std::fabs(ch.curve[last].m)) * 1e-3;
  ch.m = 0.5 * (lo + hi);
  ch.at = ch.curve[best];
  ch.at.m = ch.m;
  return ch;
}

HeadCostSamples head_cost_samples(const Map& map, const DescriptorMatrix& queries,
                                  const LocalizerConfig& config) {
  if (queries.rows() < 2) throw Error("calibrate: the drive needs at least 2 queries");
  if (config.search.step_min < 0)
    throw Error("calibrate without ground truth: step_min < 0 lets the search follow the map "
                "backwards, so the reversed drive is no off-map sample (use a drive with truth)");
  // Every node real: m far above any node cost (local-contrast costs are bounded by the
  // window's sqrt(n); raw costs by the descriptor's range).
  LocalizerConfig all_real = with_m(config, 1e30);
  HeadCostSamples s;
  const MethodRun fwd = run_graph(map, queries, all_real);
  DescriptorMatrix rev = queries.is_binary() ? DescriptorMatrix::binary(queries.rows(), queries.dims())
                                             : DescriptorMatrix::floats(queries.rows(), queries.dims());
  const std::size_t n = queries.rows();
  for (std::size_t q = 0; q < n; ++q) {
    if (queries.is_binary())
      std::memcpy(rev.mutable_code(q), queries.code(n - 1 - q), queries.words_per_row() * sizeof(std::uint64_t));
    else
      std::memcpy(rev.mutable_vec(q), queries.vec(n - 1 - q), queries.dims() * sizeof(float));
  }
  const MethodRun bwd = run_graph(map, rev, all_real);
  for (const Answer& a : fwd.best)
    if (a.present) s.on.push_back(a.score);
  for (const Answer& a : bwd.best)
    if (a.present) s.off.push_back(a.score);
  return s;
}

}  // namespace seqloc
