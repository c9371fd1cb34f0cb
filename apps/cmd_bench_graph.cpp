// `seqloc bench graph`: the online localizer on synthetic 256-bit maps of 10k and 1M
// frames. Per-query time (median, p95, p99) over the first and the last 2000 queries of a
// 100k-query stream, their ratio (flat in the stream length), cost evaluations per query,
// resident memory at the start and the end, and the exact DP search over every frame as
// the baseline measured in the same run.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>

#include "apps/bench_harness.hpp"
#include "engine/localizer.hpp"
#include "graph/exact_search.hpp"

namespace seqloc::app {
namespace {

constexpr std::size_t kStream = 100'000;
constexpr std::size_t kWindow = 2'000;

double rss_mb() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1e6;
}

// A map of random codes and a query stream that drives along it at a speed drawn from
// U(0.8, 1.2) (held 20-100 queries), each query its map frame with a quarter of the bits
// flipped, wrapping at the end of the map.
struct World {
  DescriptorMatrix map_codes, queries;
  std::vector<std::size_t> truth;
};

World make_world(std::size_t refs, std::size_t queries, std::uint64_t seed) {
  World w;
  std::mt19937_64 rng(seed);
  w.map_codes = DescriptorMatrix::binary(refs, 256);
  for (std::size_t r = 0; r < refs; ++r)
    for (int k = 0; k < 4; ++k) w.map_codes.mutable_code(r)[k] = rng();
  w.queries = DescriptorMatrix::binary(queries, 256);
  std::uniform_real_distribution<double> speed(0.8, 1.2);
  std::uniform_int_distribution<int> hold(20, 100);
  double pos = static_cast<double>(refs / 3);
  double v = speed(rng);
  int left = hold(rng);
  for (std::size_t q = 0; q < queries; ++q) {
    const std::size_t j = static_cast<std::size_t>(pos) % refs;
    w.truth.push_back(j);
    for (int k = 0; k < 4; ++k)  // each bit flipped with probability 1/4
      w.queries.mutable_code(q)[k] = w.map_codes.code(j)[k] ^ (rng() & rng());
    if (--left == 0) v = speed(rng), left = hold(rng);
    pos += v;
  }
  return w;
}

Map make_map(const World& w) {
  Map map(Describer(DescriptorConfig{}).spec());
  SequenceParts parts;
  parts.name = "synthetic";
  parts.descriptors = w.map_codes.clone();
  map.add_sequence(Sequence(std::move(parts)));
  return map;
}

struct Percentiles {
  double median, p95, p99;
};
Percentiles percentiles(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * v.size()))];
  };
  return {at(0.5), at(0.95), at(0.99)};
}

LocalizerConfig tracking_config() {
  LocalizerConfig c;
  c.search.relocalization_interval = 0;  // candidates only when lost
  // Lost must be detectable: with local contrast a random frame's cost is about 0 and a
  // true match's about -3 here, so m = -1 hides the first and keeps the second.
  c.search.non_match_cost = -1.0f;
  return c;
}

void stream_benchmark(benchmark::State& state, std::size_t refs, LocalizerConfig config) {
  const World w = make_world(refs, kStream, 42);
  const Map map = make_map(w);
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
      const std::size_t j = r.match.frame;
      const std::size_t d = j > w.truth[q] ? j - w.truth[q] : w.truth[q] - j;
      correct += r.matched && std::min(d, refs - d) <= 2;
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
  const World w = make_world(10'000, kWindow, 42);
  const Map map = make_map(w);
  for (auto _ : state) {
    std::vector<double> lazy_us, exact_us;
    Localizer loc(map, LocalizerConfig{});
    DescriptorCosts costs({&map.sequence(0).descriptors()});
    PlainLayout layout({static_cast<std::uint32_t>(w.map_codes.rows())});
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

void register_graph_benchmarks() {
  benchmark::RegisterBenchmark(
      "graph_stream_10k_default",
      [](benchmark::State& s) { stream_benchmark(s, 10'000, LocalizerConfig{}); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark(
      "graph_stream_10k_tracking",
      [](benchmark::State& s) { stream_benchmark(s, 10'000, tracking_config()); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark(
      "graph_stream_1M_tracking",
      [](benchmark::State& s) { stream_benchmark(s, 1'000'000, tracking_config()); })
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
       {"graph_stream_10k_default", "graph_stream_10k_tracking", "graph_stream_1M_tracking"}) {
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
  os << "  (default = the shipped config: candidates from the exact-scan index every 2 queries,"
        " as Nordland needs; tracking = candidates only when lost, m = -1)\n";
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
      {"median us per query at start, 10k refs, default config", K::AtMost,
       "graph_stream_10k_default", "start_median_us", 20.0, "us"},
      {"end / start median, 10k refs, default config", K::AtMost, "graph_stream_10k_default",
       "end_over_start", 1.2, ""},
      {"end / start median, 1M refs, tracking config", K::AtMost, "graph_stream_1M_tracking",
       "end_over_start", 1.2, ""},
      {"resident MB growth over the stream, 1M refs", K::AtMost, "graph_stream_1M_tracking",
       "rss_growth_mb", 16.0, "MB"},
      {"lazy search vs exact DP, 10k refs (speed-up)", K::AtLeast, "graph_exact_dp_10k", "speedup",
       10.0, "x"},
  };
  return s;
}

const RegisterBenchSuite graph_suite(make_graph_suite);

}  // namespace
}  // namespace seqloc::app
