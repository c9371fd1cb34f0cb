// `seqloc bench hashing`: every candidate index against the exact scan, in one run: binary
// 256-bit codes at 10k, 100k and 1M frames (multi-probe LSH), float vectors of 512 dims at
// 10k, 100k and 1M and of 4096 dims at 10k and 100k (randomized kd-trees; 4096 x 1M would be
// 16 GB of descriptors, more than this machine holds beside everything else). Build time,
// index memory, time per query, and recall of the exact nearest neighbour at 1 and at 10.
// Queries are planted: map descriptors with noise, so a true near neighbour exists, as for
// a place seen before.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include "bench/bench_harness.hpp"
#include "bench/bench_worlds.hpp"
#include "features/distance.hpp"
#include "hashing/candidate_index.hpp"

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;

struct Data {
  DescriptorMatrix map, queries;
};

Data binary_data(std::size_t n, std::size_t queries, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Data d{DescriptorMatrix::binary(n, 256), DescriptorMatrix::binary(queries, 256)};
  fill_random_codes(d.map, rng);
  for (std::size_t q = 0; q < queries; ++q)  // about 16 of 256 bits flipped
    flip_bits(d.map.code(rng() % n), d.queries.mutable_code(q), 4, 4, rng);
  return d;
}

// float16: the map stored as float16 (the same numbers rounded; queries from the rounded rows).
Data float_data(std::size_t n, std::size_t dims, std::size_t queries, std::uint64_t seed,
                bool float16 = false) {
  std::mt19937_64 rng(seed);
  Data d{float16 ? DescriptorMatrix::floats16(n, dims) : DescriptorMatrix::floats(n, dims),
         DescriptorMatrix::floats(queries, dims)};
  fill_unit_vectors(d.map, rng);  // unit vectors, as NetVLAD's
  std::vector<float> row;
  for (std::size_t q = 0; q < queries; ++q)  // noise of ~0.3 of the norm
    add_noise(float_row(d.map, rng() % n, row), d.queries.mutable_vec(q), dims, 0.3f, false, rng);
  return d;
}

void index_benchmark(benchmark::State& state, bool binary, std::size_t n, std::size_t dims,
                     std::size_t queries, std::string spec, bool float16) {
  const Data d = binary ? binary_data(n, queries, 7) : float_data(n, dims, queries, 7, float16);
  for (auto _ : state) {
    ExactScanIndex exact(FloatMetric::L2);
    exact.add_sequence(d.map);
    auto t0 = Clock::now();
    const auto index = make_candidate_index(spec, FloatMetric::L2);
    index->add_sequence(d.map);
    index->build();
    const double build_s = seconds_since(t0);
    double approx_s = 0, exact_s = 0, cost = 0;
    std::size_t hit1 = 0, hit10 = 0;
    for (std::size_t q = 0; q < queries; ++q) {
      t0 = Clock::now();
      const auto got = index->search(d.queries, q, 10);
      approx_s += seconds_since(t0);
      cost += static_cast<double>(index->last_search_cost());
      t0 = Clock::now();
      const auto want = exact.search(d.queries, q, 1);
      exact_s += seconds_since(t0);
      if (!got.empty() && !want.empty()) {
        hit1 += got[0].frame == want[0].frame;
        hit10 += std::any_of(got.begin(), got.end(),
                             [&](const Candidate& c) { return c.frame == want[0].frame; });
      }
    }
    const double nq = static_cast<double>(queries);
    state.SetIterationTime(approx_s / nq);
    state.counters["build_s"] = build_s;
    state.counters["index_MB"] = static_cast<double>(index->memory_bytes()) / 1e6;
    state.counters["data_MB"] = static_cast<double>(d.map.size_bytes()) / 1e6;
    state.counters["query_us"] = 1e6 * approx_s / nq;
    state.counters["exact_us"] = 1e6 * exact_s / nq;
    state.counters["speedup"] = exact_s / approx_s;
    state.counters["recall1"] = static_cast<double>(hit1) / nq;
    state.counters["recall10"] = static_cast<double>(hit10) / nq;
    state.counters["frames_costed"] = cost / nq;
    state.SetLabel(spec);
  }
}

struct Case {
  const char* name;
  bool binary;
  std::size_t frames, dims, queries;
  const char* spec;
  bool float16 = false;  // the map stored as float16
};
// LSH key bits grow with the map (about log2(frames) - 4) so buckets stay small.
const Case kCases[] = {
    {"binary256_10k", true, 10'000, 256, 300, "lsh:tables=6,key=9,probe=1"},
    {"binary256_100k", true, 100'000, 256, 300, "lsh:tables=6,key=13,probe=1"},
    {"binary256_1M", true, 1'000'000, 256, 300, "lsh:tables=8,key=20,probe=1"},
    {"float512_10k", false, 10'000, 512, 100, "kdtree:trees=4,checks=256"},
    {"float512_100k", false, 100'000, 512, 50, "kdtree:trees=4,checks=256"},
    {"float512_1M", false, 1'000'000, 512, 10, "kdtree:trees=4,checks=256"},
    {"float4096_10k", false, 10'000, 4096, 50, "kdtree:trees=4,checks=256"},
    {"float4096_100k", false, 100'000, 4096, 10, "kdtree:trees=4,checks=256"},
    // What candidate_index auto chooses at 10^6 float frames (1024 checks), float32 and
    // float16 maps, with enough planted queries for a recall to 0.01 (issue 15: >= 0.95).
    {"float512_1M_auto", false, 1'000'000, 512, 200, "kdtree:trees=4,checks=1024"},
    {"float512f16_1M_auto", false, 1'000'000, 512, 200, "kdtree:trees=4,checks=1024", true},
};

void register_hashing_benchmarks() {
  for (const Case& c : kCases)
    benchmark::RegisterBenchmark(c.name,
                                 [c](benchmark::State& s) {
                                   index_benchmark(s, c.binary, c.frames, c.dims, c.queries,
                                                   c.spec, c.float16);
                                 })
        ->Iterations(1)
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
}

void hashing_summary(const Results& r, std::ostream& os) {
  os << "\nCandidate indices vs the exact scan (k = 10, planted queries)\n";
  char line[320];
  std::snprintf(line, sizeof line, "  %-16s %-30s %8s %9s %9s %10s %10s %8s %7s %7s\n", "case",
                "index", "build s", "index MB", "data MB", "query us", "exact us", "speedup", "R@1",
                "R@10");
  os << line;
  for (const Case& c : kCases) {
    const Measurement* m = r.find(c.name);
    if (!m) continue;
    auto v = [&](const char* k) {
      const auto it = m->counters.find(k);
      return it == m->counters.end() ? 0.0 : it->second;
    };
    std::snprintf(line, sizeof line,
                  "  %-16s %-30s %8.2f %9.1f %9.1f %10.1f %10.1f %7.1fx %7.3f %7.3f\n", c.name,
                  c.spec, v("build_s"), v("index_MB"), v("data_MB"), v("query_us"), v("exact_us"),
                  v("speedup"), v("recall1"), v("recall10"));
    os << line;
  }
  os << "  (float 4096 x 1M is left out: 16 GB of descriptors. R@N = the exact nearest neighbour"
        " is among the index's first N.)\n";
}

BenchSuite make_hashing_suite() {
  BenchSuite s;
  s.name = "hashing";
  s.description =
      "Candidate indices (LSH, kd-trees) vs the exact scan: build, memory, query, recall";
  s.register_benchmarks = register_hashing_benchmarks;
  s.summary = hashing_summary;
  using K = Target::Kind;
  s.targets = {
      {"LSH at 1M binary frames: query speed-up over the exact scan", K::AtLeast, "binary256_1M",
       "speedup", 10.0, "x"},
      {"LSH at 1M binary frames: recall@10 of the exact nearest", K::AtLeast, "binary256_1M",
       "recall10", 0.95, ""},
      {"auto's kd-trees at 1M x 512 floats: recall@10 of the exact nearest", K::AtLeast,
       "float512_1M_auto", "recall10", 0.95, ""},
      {"auto's kd-trees at 1M x 512 float16: recall@10 of the exact nearest", K::AtLeast,
       "float512f16_1M_auto", "recall10", 0.95, ""},
  };
  return s;
}

const RegisterBenchSuite hashing_suite(make_hashing_suite);

}  // namespace
}  // namespace seqloc::app
