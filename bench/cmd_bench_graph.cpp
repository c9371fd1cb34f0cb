// `seqloc bench graph`: the online localizer on synthetic 256-bit maps of 10k and 1M
// frames. Per-query time (median, p95, p99) over the first and the last 2000 queries of a
// 100k-query stream whose last 2000 replay its first, their ratio (flat in the stream
// length), cost evaluations per query, resident memory at the start and the end, and the
// exact DP search over every frame as the baseline measured in the same run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "bench/bench_harness.hpp"
#include "bench/bench_worlds.hpp"
#include "engine/localizer.hpp"
#include "engine/localizer_config.hpp"
#include "graph/exact_search.hpp"

namespace seqloc::app {
namespace {

constexpr std::size_t kStream = 100'000;
constexpr std::size_t kWindow = 2'000;

// A map of random codes and a query stream that drives along it at a speed drawn from
// U(0.8, 1.2) (held 20-100 queries), each query its map frame with a quarter of the bits
// flipped, wrapping at the end of the map (bench/bench_worlds.hpp).
DriveWorld make_world(std::size_t refs, std::size_t queries, std::uint64_t seed) {
  DriveWorldParams p;
  p.frames = refs;
  p.queries = queries;
  p.start = refs / 3;
  p.flip_ands = 2;
  p.seed = seed;
  return make_drive_world(p);
}

// The stream's last kWindow queries replay its first (the same frames and noise, after one
// jump back to the start): end / start compares the same work at the stream's two ends, so
// it measures growth with the stream's length alone. Without the replay a search that asks
// the index when unsure (the speed model, whose work follows the drive's speed) read 1.44
// where 5000-query blocks along the stream all lay within 4.9 - 6.1 us.
DriveWorld make_stream_world(std::size_t refs) {
  DriveWorld w = make_world(refs, kStream, 42);
  const std::size_t words = w.queries.words_per_row();
  for (std::size_t q = 0; q < kWindow; ++q) {
    std::copy(w.queries.code(q), w.queries.code(q) + words,
              w.queries.mutable_code(kStream - kWindow + q));
    w.truth[kStream - kWindow + q] = w.truth[q];
  }
  return w;
}

void stream_benchmark(benchmark::State& state, std::size_t refs, LocalizerConfig config) {
  const DriveWorld w = make_stream_world(refs);
  const Map map = single_sequence_map(w.map.clone());
  for (auto _ : state) {
    Localizer loc(map, config);
    std::vector<double> start, end;
    double rss_start = 0;
    std::size_t evaluations = 0, correct = 0;
    for (std::size_t q = 0; q < kStream; ++q) {
      const auto t0 = std::chrono::steady_clock::now();
      const LocalizeResult r = loc.localize(w.queries, q);
      const double us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      loc.take_final_path();  // a stream consumer takes the final answers as they come
      if (q < kWindow) start.push_back(us);
      if (q >= kStream - kWindow) end.push_back(us);
      if (q == kWindow) rss_start = rss_mb();
      evaluations += r.evaluations;
      correct += r.matched && frame_distance(r.match.frame, w.truth[q], refs, true) <= 2;
    }
    const Percentiles s = percentiles(start), e = percentiles(end);
    state.SetIterationTime(s.median * 1e-6);
    state.counters["start_median_us"] = s.median;
    state.counters["start_p95_us"] = s.p95;
    state.counters["start_p99_us"] = s.p99;
    state.counters["end_median_us"] = e.median;
    state.counters["end_p95_us"] = e.p95;
    state.counters["end_p99_us"] = e.p99;
    state.counters["end_over_start"] = e.median / s.median;
    state.counters["evals_per_query"] = static_cast<double>(evaluations) / kStream;
    state.counters["accuracy"] = static_cast<double>(correct) / kStream;
    state.counters["rss_start_mb"] = rss_start;
    state.counters["rss_end_mb"] = rss_mb();
    state.counters["rss_growth_mb"] = rss_mb() - rss_start;
    state.counters["items_per_second"] = 1e6 / s.median;  // queries/s at the median time
  }
}

void exact_benchmark(benchmark::State& state) {
  // The baseline: the same costs and transitions by dynamic programming over every frame,
  // on the first 2000 queries of the 10k stream, against the lazy search on the same queries.
  const DriveWorld w = make_world(10'000, kWindow, 42);
  const Map map = single_sequence_map(w.map.clone());
  for (auto _ : state) {
    std::vector<double> lazy_us, exact_us;
    LocalizerConfig plain;
    plain.search = SearchConfig{};  // the constant-speed model on both sides
    Localizer loc(map, plain);
    DescriptorCosts costs({&map.sequence(0).descriptors()});
    PlainLayout layout({static_cast<std::uint32_t>(w.map.rows())});
    ExactSearch exact(layout, SearchConfig{}, false);
    for (std::size_t q = 0; q < kWindow; ++q) {
      auto t0 = std::chrono::steady_clock::now();
      loc.localize(w.queries, q);
      lazy_us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
      t0 = std::chrono::steady_clock::now();
      costs.set_query(w.queries, q);
      exact.step(costs);
      exact_us.push_back(
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
    const double lazy = percentiles(lazy_us).median, ex = percentiles(exact_us).median;
    state.SetIterationTime(ex * 1e-6);
    state.counters["exact_median_us"] = ex;
    state.counters["lazy_median_us"] = lazy;
    state.counters["speedup"] = ex / lazy;
  }
}

// The default: configs/default.yaml itself (the speed model), read from the source tree
// this program was built from, so that the bench measures the file users run, not a copy
// (a test holds it equal to LocalizerConfig{}).
LocalizerConfig default_localizer_config() {
  return load_localizer_config(std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml");
}

// The constant-speed model (SearchConfig{}, configs/constant-speed.yaml), asking the index
// when unsure: the default before the speed model.
LocalizerConfig constant_localizer_config() {
  LocalizerConfig c;
  c.search = SearchConfig{};
  return c;
}

// The constant-speed model on the fixed schedule (candidates every 2 queries however sure
// the search is): the default when issue 11 was filed (15 us a query), the baseline of its
// time target.
LocalizerConfig schedule_localizer_config() {
  LocalizerConfig c = constant_localizer_config();
  c.search.relocalization_confidence = 0.0f;
  return c;
}

void register_graph_benchmarks() {
  benchmark::RegisterBenchmark(
      "graph_stream_10k_default",
      [](benchmark::State& s) {
        LocalizerConfig c;
        try {
          c = default_localizer_config();
        } catch (const std::exception& e) {
          s.SkipWithError(e.what());
          return;
        }
        stream_benchmark(s, 10'000, c);
      })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark(
      "graph_stream_10k_schedule",
      [](benchmark::State& s) { stream_benchmark(s, 10'000, schedule_localizer_config()); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark(
      "graph_stream_10k_constant",
      [](benchmark::State& s) { stream_benchmark(s, 10'000, constant_localizer_config()); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark(
      "graph_stream_10k_tracking",
      [](benchmark::State& s) { stream_benchmark(s, 10'000, tracking_localizer_config()); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark(
      "graph_stream_1M_tracking",
      [](benchmark::State& s) { stream_benchmark(s, 1'000'000, tracking_localizer_config()); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("graph_exact_dp_10k", exact_benchmark)
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
}

void graph_summary(const Results& r, std::ostream& os) {
  os << "\nOnline localizer, 256-bit codes, 100k-query stream (us per query; first / last 2000)\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-28s %9s %9s %9s | %9s %9s %9s %7s %8s %8s %9s\n", "run",
                "median", "p95", "p99", "median", "p95", "p99", "evals", "acc", "rss MB",
                "end/start");
  os << line;
  for (const char* name :
       {"graph_stream_10k_default", "graph_stream_10k_schedule", "graph_stream_10k_constant",
        "graph_stream_10k_tracking",
        "graph_stream_1M_tracking"}) {
    const Measurement* m = r.find(name);
    if (!m) continue;
    auto c = [&](const char* k) {
      auto it = m->counters.find(k);
      return it == m->counters.end() ? 0.0 : it->second;
    };
    std::snprintf(line, sizeof line,
                  "  %-28s %9.1f %9.1f %9.1f | %9.1f %9.1f %9.1f %7.1f %8.3f %4.0f>%-4.0f %9.2f\n",
                  name, c("start_median_us"), c("start_p95_us"), c("start_p99_us"),
                  c("end_median_us"), c("end_p95_us"), c("end_p99_us"), c("evals_per_query"),
                  c("accuracy"), c("rss_start_mb"), c("rss_end_mb"), c("end_over_start"));
    os << line;
  }
  if (const Measurement* m = r.find("graph_exact_dp_10k")) {
    std::snprintf(
        line, sizeof line,
        "  exact DP over every frame, 10k: %.1f us per query; lazy %.1f us: %.0fx faster\n",
        m->counters.at("exact_median_us"), m->counters.at("lazy_median_us"),
        m->counters.at("speedup"));
    os << line;
  }
  os << "  (default = configs/default.yaml, the speed model; constant = the constant-speed"
        " model (configs/constant-speed.yaml), candidates when unsure; schedule = that model with"
        " candidates every 2 queries, the default when issue 11 was filed (its baseline);"
        " tracking = the constant-speed model, candidates only when lost, m = -1)\n";
}

BenchSuite make_graph_suite() {
  BenchSuite s;
  s.name = "graph";
  s.description =
      "The online localizer: per-query time over a 100k-query stream, memory, vs exact DP";
  s.register_benchmarks = register_graph_benchmarks;
  s.summary = graph_summary;
  using K = Target::Kind;
  s.targets = {
      {"median us per query at start, 10k refs, default config (speed model)", K::AtMost,
       "graph_stream_10k_default", "start_median_us", 20.0, "us"},
      {"end / start median, 10k refs, default config", K::AtMost, "graph_stream_10k_default",
       "end_over_start", 1.2, ""},
      {"end / start median, 1M refs, tracking config", K::AtMost, "graph_stream_1M_tracking",
       "end_over_start", 1.2, ""},
      {"resident MB growth over the stream, 1M refs", K::AtMost, "graph_stream_1M_tracking",
       "rss_growth_mb", 16.0, "MB"},
      {"lazy search vs exact DP, 10k refs (speed-up)", K::AtLeast, "graph_exact_dp_10k", "speedup",
       10.0, "x"},
      {"default (speed model) / constant-speed model on the fixed schedule, median at start, 10k refs",
       K::RatioAtMost, "graph_stream_10k_default", "graph_stream_10k_schedule", 2.0, "",
       "start_median_us"},
  };
  return s;
}

const RegisterBenchSuite graph_suite(make_graph_suite);

}  // namespace
}  // namespace seqloc::app
