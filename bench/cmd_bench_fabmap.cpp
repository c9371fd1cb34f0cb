// `seqloc bench fabmap`: FAB-MAP's costs on synthetic data, in one run: vocabulary training
// (k-means on float descriptors, k-majority on binary ones), the Chow-Liu tree, and the time
// per query against maps of 1k, 10k and 100k places (synthetic word sets), through the
// inverted index and, as the baseline measured in the same run, by evaluating every word
// of every place; resident memory and the index's own bytes.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>

#include "bench/bench_harness.hpp"
#include "fabmap/chow_liu.hpp"
#include "fabmap/inference.hpp"
#include "fabmap/vocabulary.hpp"

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kWords = 2000;   // vocabulary of the word-set benchmarks
constexpr std::size_t kBagWords = 40;  // words per place (density 0.02, as on Nordland)
constexpr std::size_t kQueries = 200;

double rss_mb() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1e6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// Words with a skewed frequency (word w drawn with weight 1 / (w + 10)), a bag of `n`
// distinct ones; some words follow their predecessor so the tree has structure to find.
fabmap::Bag synthetic_bag(std::mt19937_64& rng, std::size_t n) {
  static const std::discrete_distribution<std::uint32_t>::param_type weights = [] {
    std::vector<double> w(kWords);
    for (std::size_t i = 0; i < kWords; ++i) w[i] = 1.0 / (static_cast<double>(i) + 10.0);
    return std::discrete_distribution<std::uint32_t>::param_type(w.begin(), w.end());
  }();
  std::discrete_distribution<std::uint32_t> pick(weights);
  fabmap::Bag b;
  while (b.size() < n) {
    const std::uint32_t w = pick(rng);
    b.push_back(w);
    if (w + 1 < kWords && rng() % 2) b.push_back(w + 1);
    std::sort(b.begin(), b.end());
    b.erase(std::unique(b.begin(), b.end()), b.end());
  }
  return b;
}

const fabmap::ChowLiuTree& synthetic_tree() {
  static const fabmap::ChowLiuTree tree = [] {
    std::mt19937_64 rng(1);
    std::vector<fabmap::Bag> bags;
    for (int i = 0; i < 2000; ++i) bags.push_back(synthetic_bag(rng, kBagWords));
    return fabmap::train_chow_liu(bags, kWords);
  }();
  return tree;
}

void vocabulary_benchmark(benchmark::State& state, bool binary) {
  const int rows = 50'000;
  cv::Mat data;
  if (binary) {
    data.create(rows, 32, CV_8U);
    cv::RNG(1).fill(data, cv::RNG::UNIFORM, 0, 256);
  } else {
    data.create(rows, 64, CV_32F);
    cv::RNG(1).fill(data, cv::RNG::NORMAL, 0, 1);
  }
  VocabularyTrainConfig cfg;
  cfg.words = 1000;
  cfg.iterations = 10;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const Vocabulary v =
        Vocabulary::train(data, binary ? LocalFeatureType::Orb : LocalFeatureType::Kaze, cfg);
    benchmark::DoNotOptimize(v.size());
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  state.counters["descriptors"] = rows;
  state.counters["words"] = 1000;
}

void tree_benchmark(benchmark::State& state, std::size_t words) {
  std::mt19937_64 rng(2);
  std::vector<fabmap::Bag> bags;
  for (int i = 0; i < 2000; ++i) {
    if (words == kWords) {
      bags.push_back(synthetic_bag(rng, kBagWords));
      continue;
    }
    fabmap::Bag b;  // other sizes: kBagWords uniform random words
    for (std::size_t k = 0; k < kBagWords; ++k) b.push_back(static_cast<std::uint32_t>(rng() % words));
    std::sort(b.begin(), b.end());
    b.erase(std::unique(b.begin(), b.end()), b.end());
    bags.push_back(std::move(b));
  }
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const fabmap::ChowLiuTree t = fabmap::train_chow_liu(bags, words);
    benchmark::DoNotOptimize(t.parent.data());
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - t0).count());
  }
}

void query_benchmark(benchmark::State& state, std::size_t places) {
  for (auto _ : state) {
    const double rss0 = rss_mb();
    fabmap::PlaceIndex index(synthetic_tree(), fabmap::DetectorModel{});
    std::mt19937_64 rng(3);
    std::vector<fabmap::Bag> bags;
    bags.reserve(places);
    for (std::size_t p = 0; p < places; ++p) bags.push_back(synthetic_bag(rng, kBagWords));
    for (const auto& b : bags) index.add_place(b);
    // Queries: a place's bag with half its words dropped and 10 others added.
    std::vector<fabmap::Bag> queries;
    for (std::size_t q = 0; q < kQueries; ++q) {
      fabmap::Bag b;
      for (std::uint32_t w : bags[rng() % places])
        if (rng() % 2) b.push_back(w);
      const fabmap::Bag extra = synthetic_bag(rng, 10);
      b.insert(b.end(), extra.begin(), extra.end());
      std::sort(b.begin(), b.end());
      b.erase(std::unique(b.begin(), b.end()), b.end());
      queries.push_back(b);
    }
    // 500 new-place samples, as configs/fabmap.yaml: the whole query of the harness is both
    // indices plus the posterior over every place.
    fabmap::PlaceIndex samples(synthetic_tree(), fabmap::DetectorModel{});
    for (int i = 0; i < 500; ++i) samples.add_place(synthetic_bag(rng, kBagWords));
    std::vector<double> fast, slow, full;
    double postings = 0;
    for (const auto& q : queries) {
      const auto t0 = Clock::now();
      const auto ll = index.log_likelihoods(q);
      benchmark::DoNotOptimize(std::max_element(ll.begin(), ll.end()));
      fast.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      postings += static_cast<double>(index.postings_visited(q));
      const auto t1 = Clock::now();
      const auto post =
          fabmap::posterior(index.log_likelihoods(q), samples.log_likelihoods(q), 0.9);
      benchmark::DoNotOptimize(post.log_p_new);
      full.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t1).count());
    }
    // The full evaluation over every word of every place: a few queries are enough.
    const std::size_t brute_queries = places >= 100'000 ? 3 : 10;
    for (std::size_t i = 0; i < brute_queries; ++i) {
      const auto t0 = Clock::now();
      const auto ll = index.log_likelihoods_brute(queries[i]);
      benchmark::DoNotOptimize(std::max_element(ll.begin(), ll.end()));
      slow.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    const double f = median(fast), s = median(slow);
    state.SetIterationTime(f * 1e-6);
    state.counters["index_median_us"] = f;
    state.counters["brute_median_us"] = s;
    state.counters["posterior_median_us"] = median(full);
    state.counters["speedup"] = s / f;
    state.counters["postings_per_query"] = postings / static_cast<double>(queries.size());
    state.counters["index_mb"] = static_cast<double>(index.memory_bytes()) / 1e6;
    state.counters["rss_growth_mb"] = rss_mb() - rss0;
    state.counters["rss_mb"] = rss_mb();
  }
}

void register_fabmap_benchmarks() {
  auto once = [](benchmark::internal::Benchmark* b) {
    b->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
  };
  once(benchmark::RegisterBenchmark("fabmap_vocabulary_kmeans_50k_to_1000",
                                    [](benchmark::State& s) { vocabulary_benchmark(s, false); }));
  once(benchmark::RegisterBenchmark("fabmap_vocabulary_kmajority_50k_to_1000",
                                    [](benchmark::State& s) { vocabulary_benchmark(s, true); }));
  once(benchmark::RegisterBenchmark("fabmap_chow_liu_2000_words_2000_bags",
                                    [](benchmark::State& s) { tree_benchmark(s, kWords); }));
  // The sparse candidate search (fabmap/chow_liu.hpp) makes a 100k-word tree practical.
  once(benchmark::RegisterBenchmark("fabmap_chow_liu_100k_words_2000_bags",
                                    [](benchmark::State& s) { tree_benchmark(s, 100'000); }));
  for (std::size_t n : {1'000, 10'000, 100'000}) {
    const std::string name = "fabmap_query_" + std::to_string(n / 1000) + "k";
    benchmark::RegisterBenchmark(name.c_str(), [n](benchmark::State& s) { query_benchmark(s, n); })
        ->Iterations(1)
        ->UseManualTime()
        ->Unit(benchmark::kMicrosecond);
  }
}

void fabmap_summary(const Results& r, std::ostream& os) {
  char line[256];
  os << "\nFAB-MAP training (one run each)\n";
  for (const char* name :
       {"fabmap_vocabulary_kmeans_50k_to_1000", "fabmap_vocabulary_kmajority_50k_to_1000",
        "fabmap_chow_liu_2000_words_2000_bags", "fabmap_chow_liu_100k_words_2000_bags"}) {
    if (const Measurement* m = r.find(name)) {
      std::snprintf(line, sizeof line, "  %-42s %9.2f s\n", name, m->real_ns * 1e-9);
      os << line;
    }
  }
  os << "\nFAB-MAP query, 2000 words, 40 per place (us per query; inverted index vs every word of "
        "every\n"
        "place; +posterior = the harness's whole query: places, 500 new-place samples, "
        "posterior)\n";
  std::snprintf(line, sizeof line, "  %-18s %10s %12s %9s %12s %10s %9s %8s\n", "map", "index",
                "full eval", "speedup", "+posterior", "postings", "index MB", "rss MB");
  os << line;
  for (const char* name : {"fabmap_query_1k", "fabmap_query_10k", "fabmap_query_100k"}) {
    const Measurement* m = r.find(name);
    if (!m) continue;
    auto c = [&](const char* k) {
      auto it = m->counters.find(k);
      return it == m->counters.end() ? 0.0 : it->second;
    };
    std::snprintf(line, sizeof line, "  %-18s %10.1f %12.1f %8.0fx %12.1f %10.0f %9.1f %8.0f\n",
                  name, c("index_median_us"), c("brute_median_us"), c("speedup"),
                  c("posterior_median_us"), c("postings_per_query"), c("index_mb"), c("rss_mb"));
    os << line;
  }
}

BenchSuite make_fabmap_suite() {
  BenchSuite s;
  s.name = "fabmap";
  s.description = "FAB-MAP: vocabulary and tree training, query time vs map size (1k-100k places)";
  s.register_benchmarks = register_fabmap_benchmarks;
  s.summary = fabmap_summary;
  using K = Target::Kind;
  s.targets = {
      {"inverted index vs full evaluation, 10k places (speed-up)", K::AtLeast, "fabmap_query_10k",
       "speedup", 10.0, "x"},
      {"median us per query, 100k places", K::AtMost, "fabmap_query_100k", "index_median_us",
       20000.0, "us"},
  };
  return s;
}

const RegisterBenchSuite fabmap_suite(make_fabmap_suite);

}  // namespace
}  // namespace seqloc::app
