// `seqloc bench stream`: memory of an endless query stream. The online run of `seqloc
// localize` (runs/online_run.hpp: results and final path written as they come, streaming
// time quantiles; runs/run_picture.hpp: the bounded picture) over a 10^6-query stream
// against a 10k-frame synthetic map; resident memory after 10^4 and after 10^6 queries, with
// and without the picture. Target: growth <= 5% (the ratio measured in the same run).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

#include "bench/bench_harness.hpp"
#include "bench/bench_worlds.hpp"
#include "engine/localizer.hpp"
#include "runs/online_run.hpp"
#include "runs/run_picture.hpp"

namespace seqloc::app {
namespace {

constexpr std::size_t kRefs = 10'000;
constexpr std::size_t kEarly = 10'000;
constexpr std::size_t kQueries = 1'000'000;

void stream_rss_benchmark(benchmark::State& state, bool picture) {
  DriveWorldParams p;
  p.frames = kRefs;
  p.queries = kQueries;
  p.start = kRefs / 3;
  p.seed = 7;
  const DriveWorld w = make_drive_world(p);
  const Map map = single_sequence_map(w.map.clone());
  std::random_device rd;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("seqloc-bench-stream-" + std::to_string(rd()));
  std::filesystem::create_directories(dir);
  for (auto _ : state) {
    Localizer loc(map, tracking_localizer_config());
    OnlineRun run((dir / "r.csv").string(), (dir / "r.final.csv").string(), {"synthetic"});
    std::unique_ptr<RunPicture> pic;
    if (picture) {
      loc.record_explored(true);
      pic = std::make_unique<RunPicture>(kRefs);
    }
    double rss_early = 0;
    const auto start = std::chrono::steady_clock::now();
    for (std::size_t q = 0; q < kQueries; ++q) {
      const auto t0 = std::chrono::steady_clock::now();
      const LocalizeResult r = loc.localize(w.queries, q);
      const double us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      std::vector<PathEntry> committed = loc.take_final_path();
      const std::size_t i = run.answered(r, us, committed);
      if (pic) {
        pic->add_query(i, loc.last_costs(), loc.last_explored());
        for (const PathEntry& e : committed) pic->add_path(e);
      }
      if (q + 1 == kEarly) rss_early = rss_mb();
    }
    std::vector<PathEntry> rest = loc.finish();
    run.finish(rest);
    const double rss_end = rss_mb();
    if (pic) pic->write((dir / "r.png").string());
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(secs);
    state.counters["rss_1e4_mb"] = rss_early;
    state.counters["rss_1e6_mb"] = rss_end;
    state.counters["growth"] = rss_end / rss_early;
    state.counters["median_us"] = run.micros().median();
    state.counters["final_rows"] = static_cast<double>(run.frames());
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

void register_stream_benchmarks() {
  benchmark::RegisterBenchmark("stream_rss_1M",
                               [](benchmark::State& s) { stream_rss_benchmark(s, false); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kSecond);
  benchmark::RegisterBenchmark("stream_rss_1M_picture",
                               [](benchmark::State& s) { stream_rss_benchmark(s, true); })
      ->Iterations(1)
      ->UseManualTime()
      ->Unit(benchmark::kSecond);
}

void stream_summary(const Results& r, std::ostream& os) {
  os << "\nOnline run over 10^6 queries, 10k-frame map (resident MB after 10^4 / 10^6 queries)\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-24s %10s %10s %8s %10s\n", "run", "1e4", "1e6", "ratio",
                "median us");
  os << line;
  for (const char* name : {"stream_rss_1M", "stream_rss_1M_picture"}) {
    const Measurement* m = r.find(name);
    if (!m) continue;
    std::snprintf(line, sizeof line, "  %-24s %10.1f %10.1f %8.3f %10.1f\n", name,
                  m->counters.at("rss_1e4_mb"), m->counters.at("rss_1e6_mb"),
                  m->counters.at("growth"), m->counters.at("median_us"));
    os << line;
  }
}

BenchSuite make_stream_suite() {
  BenchSuite s;
  s.name = "stream";
  s.description = "Memory of an endless localize stream: RSS at 10^4 and 10^6 queries";
  s.register_benchmarks = register_stream_benchmarks;
  s.summary = stream_summary;
  using K = Target::Kind;
  s.targets = {
      {"RSS at 1e6 / at 1e4 queries", K::AtMost, "stream_rss_1M", "growth", 1.05, "x"},
      {"RSS at 1e6 / at 1e4 queries, with --picture", K::AtMost, "stream_rss_1M_picture",
       "growth", 1.05, "x"},
  };
  return s;
}

const RegisterBenchSuite stream_suite(make_stream_suite);

}  // namespace
}  // namespace seqloc::app
