// `seqloc bench <suite>`: Google Benchmark suites of the engine's hot paths. A suite is a set
// of benchmarks plus the targets it is measured against; the harness below (running,
// collecting, the PASS/MISS table, --json) is shared, so a new suite (`bench map`,
// `bench graph`, ...) is one make_*_suite() function added to bench_suites(). A command file
// of its own can also hang a subcommand under `bench` by registering with an order above 90
// and calling app.get_subcommand("bench")->add_subcommand(...).
//
// Targets are informational: the command exits 0 whenever the benchmarks ran, MISS or not.
#include <benchmark/benchmark.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "apps/command_registry.hpp"
#include "bench/bench_harness.hpp"
#include "features/distance.hpp"
#include "features/ldb.hpp"
#include "features/sequence_distance.hpp"
#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"

namespace seqloc::app {
namespace {

// ------------------------------------------------------------------ shared harness

double to_ns(benchmark::TimeUnit unit) {
  switch (unit) {
    case benchmark::kNanosecond:
      return 1.0;
    case benchmark::kMicrosecond:
      return 1e3;
    case benchmark::kMillisecond:
      return 1e6;
    case benchmark::kSecond:
      return 1e9;
  }
  return 1.0;
}

// Prints as the console reporter does and keeps every run for the tables and the JSON.
class CollectingReporter : public benchmark::ConsoleReporter {
 public:
  using benchmark::ConsoleReporter::ConsoleReporter;

  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.error_occurred) {
        errors_.push_back(run.benchmark_name() + ": " + run.error_message);
        continue;
      }
      Measurement m;
      m.name = run.run_name.function_name;  // without /min_time:... and such suffixes
      m.aggregate = run.run_type == Run::RT_Aggregate ? run.aggregate_name : "";
      m.real_ns = run.GetAdjustedRealTime() * to_ns(run.time_unit);
      m.cpu_ns = run.GetAdjustedCPUTime() * to_ns(run.time_unit);
      m.iterations = run.iterations;
      m.label = run.report_label;
      const auto items = run.counters.find("items_per_second");
      if (items != run.counters.end()) m.items_per_second = items->second.value;
      for (const auto& [key, counter] : run.counters) m.counters[key] = counter.value;
      results_.push_back(m);
    }
    benchmark::ConsoleReporter::ReportRuns(runs);
  }

  const std::vector<Measurement>& results() const { return results_; }
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::vector<Measurement> results_;
  std::vector<std::string> errors_;
};

TargetOutcome evaluate(const Target& t, const Results& results) {
  TargetOutcome o{&t, false, 0.0, false};
  const Measurement* fast = results.find(t.fast);
  if (fast == nullptr) return o;
  if (t.kind == Target::Kind::Rate) {
    o.value = fast->items_per_second;
  } else if (t.kind == Target::Kind::RatioAtMost) {
    const Measurement* slow = results.find(t.slow);
    if (slow == nullptr) return o;
    const auto a = fast->counters.find(t.counter), b = slow->counters.find(t.counter);
    if (a == fast->counters.end() || b == slow->counters.end() || b->second <= 0) return o;
    o.value = a->second / b->second;
    o.measured = true;
    o.pass = o.value <= t.wanted;
    return o;
  } else if (t.kind == Target::Kind::AtMost || t.kind == Target::Kind::AtLeast) {
    const auto c = fast->counters.find(t.slow);
    if (c == fast->counters.end()) return o;
    o.value = c->second;
    o.measured = true;
    o.pass = t.kind == Target::Kind::AtMost ? o.value <= t.wanted : o.value >= t.wanted;
    return o;
  } else {
    const Measurement* slow = results.find(t.slow);
    if (slow == nullptr || fast->cpu_ns <= 0) return o;
    o.value = slow->cpu_ns / fast->cpu_ns;
  }
  o.measured = true;
  o.pass = o.value >= t.wanted;
  return o;
}

void write_json(const std::string& path, const BenchSuite& suite, const MachineInfo& machine,
                const Results& results, const std::vector<TargetOutcome>& outcomes) {
  nlohmann::ordered_json j;
  j["suite"] = suite.name;
  j["machine"] = machine_json(machine);
  if (suite.json) suite.json(results, j);
  nlohmann::ordered_json kernels = nlohmann::ordered_json::array();
  for (const HammingKernel k : available_hamming_kernels()) kernels.push_back(to_string(k));
  j["hamming_kernels"] = std::move(kernels);
  j["hamming_auto"] = to_string(resolve_hamming_kernel(HammingKernel::Auto));
  nlohmann::ordered_json benchmarks = nlohmann::ordered_json::array();
  for (const Measurement& m : results.all()) {
    nlohmann::ordered_json b;
    b["name"] = m.name;
    b["aggregate"] = m.aggregate;
    b["label"] = m.label;
    b["iterations"] = m.iterations;
    b["real_time_ns"] = json_number(m.real_ns);
    b["cpu_time_ns"] = json_number(m.cpu_ns);
    b["items_per_second"] = json_number(m.items_per_second);
    nlohmann::ordered_json counters = nlohmann::ordered_json::object();
    for (const auto& [key, value] : m.counters) counters[key] = json_number(value);
    b["counters"] = std::move(counters);
    benchmarks.push_back(std::move(b));
  }
  j["benchmarks"] = std::move(benchmarks);
  nlohmann::ordered_json targets = nlohmann::ordered_json::array();
  for (const TargetOutcome& o : outcomes) {
    nlohmann::ordered_json t;
    t["target"] = o.target->what;
    t["unit"] = o.target->unit;
    t["wanted"] = json_number(o.target->wanted);
    t["measured"] = o.measured ? json_number(o.value) : nlohmann::ordered_json(nullptr);
    t["result"] = o.measured ? (o.pass ? "PASS" : "MISS") : "NOT RUN";
    targets.push_back(std::move(t));
  }
  j["targets"] = std::move(targets);
  write_json_file(path, j);
}

void print_targets(const std::vector<TargetOutcome>& outcomes, std::ostream& os) {
  os << "\nTargets (informational)\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-62s %12s %12s  %s\n", "target", "measured", "wanted",
                "result");
  os << line;
  for (const TargetOutcome& o : outcomes) {
    const Target::Kind kind = o.target->kind;
    const bool ratio = kind == Target::Kind::Speedup;
    const bool counter = kind == Target::Kind::AtMost || kind == Target::Kind::AtLeast ||
                         kind == Target::Kind::RatioAtMost;
    char measured[32], wanted[32];
    if (o.measured)
      std::snprintf(measured, sizeof measured,
                    ratio     ? "%.1f%s"
                    : counter ? "%.3g %s"
                              : "%.0f %s",
                    o.value, o.target->unit.c_str());
    else
      std::snprintf(measured, sizeof measured, "-");
    if (counter)
      std::snprintf(wanted, sizeof wanted, "%s %g",
                    kind == Target::Kind::AtLeast ? ">=" : "<=", o.target->wanted);
    else
      std::snprintf(wanted, sizeof wanted, ratio ? ">= %g%s" : ">= %g", o.target->wanted,
                    ratio ? o.target->unit.c_str() : "");
    std::snprintf(line, sizeof line, "  %-62s %12s %12s  %s\n", o.target->what.c_str(), measured,
                  wanted, o.measured ? (o.pass ? "PASS" : "MISS") : "NOT RUN");
    os << line;
  }
}

// Default minimum time per benchmark, seconds: the whole kernels suite stays well under a
// minute. A --benchmark_min_time given by the user comes later on the line and wins.
constexpr const char* kDefaultMinTime = "--benchmark_min_time=0.2";

void run_suite(const BenchSuite& suite, const std::vector<std::string>& passthrough,
               const std::string& json_path) {
  for (const std::string& arg : passthrough)
    if (arg.rfind("--benchmark_", 0) != 0)
      throw Error("unexpected argument '" + arg +
                  "' (only Google Benchmark flags such as --benchmark_filter=REGEX pass through)");
  std::vector<std::string> args{"seqloc bench " + suite.name, kDefaultMinTime};
  args.insert(args.end(), passthrough.begin(), passthrough.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  int argc = static_cast<int>(args.size());
  benchmark::Initialize(&argc, argv.data());
  const MachineInfo machine = describe_machine();
  std::cout << machine_line(machine) << std::endl;
  if (benchmark::ReportUnrecognizedArguments(argc, argv.data()))
    throw Error("unrecognised Google Benchmark flag");

  suite.register_benchmarks();
  CollectingReporter reporter(isatty(STDOUT_FILENO) ? benchmark::ConsoleReporter::OO_ColorTabular
                                                    : benchmark::ConsoleReporter::OO_Tabular);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::ClearRegisteredBenchmarks();  // frees the data the benchmarks hold
  benchmark::Shutdown();

  const Results results(reporter.results());
  if (suite.summary) suite.summary(results, std::cout);
  std::vector<TargetOutcome> outcomes;
  for (const Target& t : suite.targets) outcomes.push_back(evaluate(t, results));
  print_targets(outcomes, std::cout);
  if (!json_path.empty()) {
    write_json(json_path, suite, machine, results, outcomes);
    std::cout << "\nResults written to " << json_path << "\n";
  }
  if (!reporter.errors().empty()) {
    std::string all;
    for (const std::string& e : reporter.errors()) all += "\n  " + e;
    throw Error("some benchmarks failed:" + all);
  }
}

// ------------------------------------------------------------------ bench kernels

constexpr std::size_t kCodeBits = 256;
constexpr std::size_t kHammingSizes[] = {10'000, 100'000, 1'000'000};
constexpr std::size_t kSequenceRefs = 10'000;
constexpr std::size_t kSequenceLengths[] = {10, 100, 300};
constexpr int kBfMatcherRows = 1 << 17;

DescriptorMatrix random_codes(std::size_t rows, std::size_t bits, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  DescriptorMatrix m = DescriptorMatrix::binary(rows, bits);
  const std::size_t words = m.words_per_row();
  auto* data = rows > 0 ? m.mutable_code(0) : nullptr;
  for (std::size_t i = 0; i < rows * words; ++i) data[i] = rng();
  if (bits % 64 != 0)
    for (std::size_t r = 0; r < rows; ++r) data[r * words + words - 1] &= (1ULL << (bits % 64)) - 1;
  return m;
}

// Data shared by the kernel benchmarks, made on first use (Google Benchmark calls each
// benchmark function several times while it finds an iteration count) and freed with them.
class KernelData {
 public:
  const DescriptorMatrix& query() { return get(query_, 1, 1); }
  const DescriptorMatrix& refs(std::size_t n) { return get(refs_[n], n, 1000 + n); }
  // The same codes as a CV_8U matrix (zero-copy: the packing is OpenCV's byte layout).
  cv::Mat as_mat(const DescriptorMatrix& m) {
    return cv::Mat(static_cast<int>(m.rows()), static_cast<int>(m.row_bytes()), CV_8U,
                   const_cast<void*>(m.data()));
  }
  const DescriptorMatrix& sequence_queries() { return get(seq_queries_, 2000, 7); }
  const DescriptorMatrix& sequence_refs() { return get(seq_refs_, kSequenceRefs, 8); }
  const DescriptorMatrix& concatenated_refs(std::size_t length) {
    auto& slot = concatenated_[length];
    if (!slot)
      slot = std::make_unique<DescriptorMatrix>(concatenate_sequences(sequence_refs(), length));
    return *slot;
  }

 private:
  static const DescriptorMatrix& get(std::unique_ptr<DescriptorMatrix>& slot, std::size_t rows,
                                     std::uint64_t seed) {
    if (!slot) slot = std::make_unique<DescriptorMatrix>(random_codes(rows, kCodeBits, seed));
    return *slot;
  }
  std::unique_ptr<DescriptorMatrix> query_, seq_queries_, seq_refs_;
  std::map<std::size_t, std::unique_ptr<DescriptorMatrix>> refs_;
  std::map<std::size_t, std::unique_ptr<DescriptorMatrix>> concatenated_;
};

// Index of the smallest distance, first on ties: the minimum of each block of 256 (a loop
// over signed values that plain SSE2 vectorises; std::min_element does not and measured
// 3x slower), then a search inside the first block holding the overall minimum.
std::size_t nearest(const std::vector<std::uint32_t>& d) {
  constexpr std::size_t kBlock = 256;
  std::int32_t best = std::numeric_limits<std::int32_t>::max();  // distances are < 2^31
  std::size_t best_block = 0;
  for (std::size_t first = 0; first < d.size(); first += kBlock) {
    const std::size_t last = std::min(d.size(), first + kBlock);
    std::int32_t m = std::numeric_limits<std::int32_t>::max();
    for (std::size_t i = first; i < last; ++i) m = std::min(m, static_cast<std::int32_t>(d[i]));
    if (m < best) {
      best = m;
      best_block = first;
    }
  }
  const auto begin = d.begin() + static_cast<std::ptrdiff_t>(best_block);
  return static_cast<std::size_t>(std::find(begin, d.end(), static_cast<std::uint32_t>(best)) -
                                  d.begin());
}

std::string hamming_name(const std::string& variant, std::size_t n) {
  return "hamming/" + variant + "/" + std::to_string(n);
}
std::string nearest_name(const std::string& variant, std::size_t n) {
  return "nearest/" + variant + "/" + std::to_string(n);
}
std::string sequence_name(const std::string& method, std::size_t length) {
  return "sequence/" + method + "/L:" + std::to_string(length);
}
const char* const kLdbName = "ldb/describe_64x64";

void register_kernel_benchmarks() {
  cv::setNumThreads(1);  // every benchmark here is one core
  auto data = std::make_shared<KernelData>();
  // CPU time, not wall time: every benchmark is single-threaded, and on a shared machine the
  // wall time also counts the other processes' turns.
  auto configure = [](benchmark::internal::Benchmark* b) { b->Unit(benchmark::kMicrosecond); };

  std::vector<HammingKernel> kernels = available_hamming_kernels();
  kernels.push_back(HammingKernel::Auto);
  for (std::size_t n : kHammingSizes) {
    for (HammingKernel k : kernels) {
      configure(benchmark::RegisterBenchmark(
          hamming_name(to_string(k), n).c_str(), [data, n, k](benchmark::State& st) {
            const DescriptorMatrix& refs = data->refs(n);
            const std::uint64_t* q = data->query().code(0);
            std::vector<std::uint32_t> out(n);
            for (auto _ : st) {
              hamming_one_to_many(q, refs, out.data(), k);
              benchmark::DoNotOptimize(out.data());
              benchmark::ClobberMemory();
            }
            st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
            st.SetLabel(to_string(resolve_hamming_kernel(k)));
          }));
    }
    // OpenCV's own all-distances call, the same output as ours.
    configure(benchmark::RegisterBenchmark(
        hamming_name("opencv_batch_distance", n).c_str(), [data, n](benchmark::State& st) {
          const cv::Mat refs = data->as_mat(data->refs(n));
          const cv::Mat q = data->as_mat(data->query());
          cv::Mat dist;
          for (auto _ : st) {
            cv::batchDistance(q, refs, dist, CV_32S, cv::noArray(), cv::NORM_HAMMING);
            benchmark::DoNotOptimize(dist.data);
          }
          st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
        }));
    // The nearest reference, the task BFMatcher::match does: our distances plus an argmin
    // against BFMatcher with the references added and trained once (as a map would be).
    configure(benchmark::RegisterBenchmark(
        nearest_name("auto", n).c_str(), [data, n](benchmark::State& st) {
          const DescriptorMatrix& refs = data->refs(n);
          const std::uint64_t* q = data->query().code(0);
          std::vector<std::uint32_t> out(n);
          for (auto _ : st) {
            hamming_one_to_many(q, refs, out.data());
            benchmark::DoNotOptimize(nearest(out));
          }
          st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
        }));
    configure(benchmark::RegisterBenchmark(
        nearest_name("opencv_bfmatcher", n).c_str(), [data, n](benchmark::State& st) {
          // BFMatcher takes at most 2^18 - 1 rows per train image, so larger sets are given
          // as a collection of images; match() returns the best over all of them.
          cv::BFMatcher matcher(cv::NORM_HAMMING, false);
          const cv::Mat all = data->as_mat(data->refs(n));
          std::vector<cv::Mat> parts;
          for (int first = 0; first < all.rows; first += kBfMatcherRows)
            parts.push_back(all.rowRange(first, std::min(all.rows, first + kBfMatcherRows)));
          matcher.add(parts);
          matcher.train();
          const cv::Mat q = data->as_mat(data->query());
          std::vector<cv::DMatch> matches;
          for (auto _ : st) {
            matcher.match(q, matches);
            benchmark::DoNotOptimize(matches.data());
          }
          st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(n));
        }));
  }

  configure(benchmark::RegisterBenchmark(kLdbName, [](benchmark::State& st) {
    const Ldb ldb;
    cv::RNG rng(42);
    std::vector<cv::Mat> images(16);
    for (cv::Mat& img : images) {
      img.create(64, 64, CV_8UC1);
      rng.fill(img, cv::RNG::UNIFORM, 0, 256);
    }
    std::vector<std::uint64_t> code(ldb.words());
    std::size_t i = 0;
    for (auto _ : st) {
      ldb.describe(images[i++ % images.size()], code.data());
      benchmark::DoNotOptimize(code.data());
      benchmark::ClobberMemory();
    }
    st.SetItemsProcessed(st.iterations());
    st.SetLabel(ldb.selection().name + ", " + std::to_string(ldb.bits()) + " bits");
  }));

  for (std::size_t length : kSequenceLengths) {
    configure(benchmark::RegisterBenchmark(
        sequence_name("diagonal", length).c_str(), [data, length](benchmark::State& st) {
          const DescriptorMatrix& queries = data->sequence_queries();
          SequenceDistanceStream stream(data->sequence_refs(), length);
          std::size_t i = 0;
          for (; i < length; ++i) stream.push(queries.code(i % queries.rows()));  // steady state
          for (auto _ : st) {
            const auto& row = stream.push(queries.code(i++ % queries.rows()));
            benchmark::DoNotOptimize(row.data());
          }
          st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(kSequenceRefs));
        }));
    configure(benchmark::RegisterBenchmark(
        sequence_name("concatenation", length).c_str(), [data, length](benchmark::State& st) {
          const DescriptorMatrix& queries = data->sequence_queries();
          const DescriptorMatrix& refs = data->concatenated_refs(length);  // made once, untimed
          const std::size_t words = queries.words_per_row();
          std::vector<std::uint64_t> query(length * words);
          std::vector<std::uint32_t> out(refs.rows());
          const std::size_t frames = queries.rows() - length + 1;
          std::size_t i = 0;
          for (auto _ : st) {
            // The plain way per query: concatenate its last L codes, then one Hamming scan.
            const std::size_t first = i++ % frames;
            for (std::size_t f = 0; f < length; ++f)
              std::memcpy(query.data() + f * words, queries.code(first + f),
                          words * sizeof(std::uint64_t));
            hamming_one_to_many(query.data(), refs, out.data());
            benchmark::DoNotOptimize(out.data());
          }
          st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(kSequenceRefs));
        }));
  }
}

std::string format_us(const Results& r, const std::string& name) {
  const Measurement* m = r.find(name);
  if (m == nullptr) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", m->cpu_ns / 1e3);
  return buf;
}

void kernel_summary(const Results& r, std::ostream& os) {
  char line[256];
  os << "\nOne " << kCodeBits
     << "-bit query against N random codes, microseconds (CPU) per query\n";
  std::snprintf(line, sizeof line, "  %-44s %10s %10s %10s\n", "variant", "10k", "100k", "1M");
  os << line;
  auto row = [&](const std::string& label, auto name_of) {
    std::snprintf(line, sizeof line, "  %-44s %10s %10s %10s\n", label.c_str(),
                  format_us(r, name_of(kHammingSizes[0])).c_str(),
                  format_us(r, name_of(kHammingSizes[1])).c_str(),
                  format_us(r, name_of(kHammingSizes[2])).c_str());
    os << line;
  };
  for (HammingKernel k : available_hamming_kernels()) {
    const std::string label = k == HammingKernel::Scalar ? "scalar (bit-trick popcount, plain loop)"
                                                         : "seqloc " + to_string(k);
    row(label, [&](std::size_t n) { return hamming_name(to_string(k), n); });
  }
  row("seqloc auto (= " + to_string(resolve_hamming_kernel(HammingKernel::Auto)) + ")",
      [&](std::size_t n) { return hamming_name("auto", n); });
  row("OpenCV cv::batchDistance NORM_HAMMING",
      [&](std::size_t n) { return hamming_name("opencv_batch_distance", n); });
  row("nearest: seqloc auto + argmin", [&](std::size_t n) { return nearest_name("auto", n); });
  row("nearest: OpenCV BFMatcher::match (trained)",
      [&](std::size_t n) { return nearest_name("opencv_bfmatcher", n); });

  os << "\nSequence distance, one query against " << kSequenceRefs
     << " references, microseconds (CPU) per query\n";
  std::snprintf(line, sizeof line, "  %-8s %14s %14s %10s\n", "L", "diagonal", "concatenation",
                "speed-up");
  os << line;
  for (std::size_t length : kSequenceLengths) {
    const Measurement* d = r.find(sequence_name("diagonal", length));
    const Measurement* c = r.find(sequence_name("concatenation", length));
    char ratio[32] = "-";
    if (d != nullptr && c != nullptr)
      std::snprintf(ratio, sizeof ratio, "%.1fx", c->cpu_ns / d->cpu_ns);
    std::snprintf(line, sizeof line, "  %-8zu %14s %14s %10s\n", length,
                  format_us(r, sequence_name("diagonal", length)).c_str(),
                  format_us(r, sequence_name("concatenation", length)).c_str(), ratio);
    os << line;
  }

  if (const Measurement* m = r.find(kLdbName)) {
    std::snprintf(line, sizeof line,
                  "\nLDB (%s) on 64x64 grey images, one core: %.1f us per image, %.0f images/s\n",
                  m->label.c_str(), m->cpu_ns / 1e3, m->items_per_second);
    os << line;
  }
}

BenchSuite make_kernels_suite() {
  BenchSuite s;
  s.name = "kernels";
  s.description =
      "Distance kernels (Hamming variants vs OpenCV), LDB per image, sequence distances";
  s.register_benchmarks = register_kernel_benchmarks;
  s.summary = kernel_summary;
  s.targets = {
      {"Hamming nearest, seqloc auto vs BFMatcher::match, 100k x 256 b", Target::Kind::Speedup,
       nearest_name("auto", 100'000), nearest_name("opencv_bfmatcher", 100'000), 2.5, "x"},
      {"Sequence distance, diagonal sums vs concatenation, L=300", Target::Kind::Speedup,
       sequence_name("diagonal", 300), sequence_name("concatenation", 300), 20.0, "x"},
      {"LDB descriptors on 64x64 input, one core", Target::Kind::Rate, kLdbName, "", 30'000.0,
       "images/s"},
  };
  return s;
}

std::vector<BenchSuite> bench_suites() {
  std::vector<BenchSuite> all{make_kernels_suite()};
  for (const auto& make : extra_bench_suites()) all.push_back(make());
  return all;
}

void add_bench_command(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks of the engine's hot paths");
  bench->require_subcommand(1);
  for (BenchSuite& suite : bench_suites()) {
    auto json_path = std::make_shared<std::string>();
    auto shared_suite = std::make_shared<BenchSuite>(std::move(suite));
    CLI::App* sub = bench->add_subcommand(shared_suite->name, shared_suite->description);
    sub->add_option("--json", *json_path, "Also write the results as JSON to this file");
    if (shared_suite->add_options) shared_suite->add_options(*sub);
    sub->allow_extras();  // --benchmark_filter=REGEX and other Google Benchmark flags
    sub->footer(
        "Google Benchmark flags pass through in --flag=value form, e.g. "
        "--benchmark_filter=hamming --benchmark_repetitions=3 --benchmark_min_time=1 (default 0.2 "
        "s per benchmark).");
    sub->callback(
        [sub, json_path, shared_suite] { run_suite(*shared_suite, sub->remaining(), *json_path); });
  }
}

const RegisterCommand registration("bench", 90, add_bench_command);

}  // namespace

namespace {
std::string first_value(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) != 0) continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string v = line.substr(colon + 1);
    const auto first = v.find_first_not_of(" \t");
    return first == std::string::npos ? "" : v.substr(first);
  }
  return "";
}

std::string human_bytes(int bytes) {
  char buf[32];
  if (bytes >= (1 << 20) && bytes % (1 << 20) == 0)
    std::snprintf(buf, sizeof buf, "%d MiB", bytes >> 20);
  else if (bytes >= 1024)
    std::snprintf(buf, sizeof buf, "%d KiB", bytes >> 10);
  else
    std::snprintf(buf, sizeof buf, "%d B", bytes);
  return buf;
}
}  // namespace

MachineInfo describe_machine() {
  MachineInfo m;
  m.cpu_model = first_value("/proc/cpuinfo", "model name");
  if (m.cpu_model.empty()) m.cpu_model = "unknown CPU";
  m.hardware_threads = std::thread::hardware_concurrency();
  const std::string mem = first_value("/proc/meminfo", "MemTotal");  // "24576000 kB"
  if (!mem.empty()) m.memory_total_mb = std::atof(mem.c_str()) * 1024.0 / 1e6;
  struct utsname u {};
  if (uname(&u) == 0) m.os = std::string(u.sysname) + " " + u.release + " " + u.machine;
#if defined(__clang__)
  m.compiler = std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  m.compiler = std::string("GCC ") + __VERSION__;
#else
  m.compiler = "unknown compiler";
#endif
#ifdef SEQLOC_BUILD_TYPE
  m.build_type = SEQLOC_BUILD_TYPE;
#endif
  if (m.build_type.empty()) m.build_type = "unknown";
#ifdef NDEBUG
  m.build_type += " (asserts off)";
#else
  m.build_type += " (asserts on)";
#endif
  m.hamming_kernel = to_string(resolve_hamming_kernel(HammingKernel::Auto));
  const benchmark::CPUInfo& cpu = benchmark::CPUInfo::Get();
  m.benchmark_cpus = cpu.num_cpus;
  m.benchmark_mhz = cpu.cycles_per_second / 1e6;
  m.cpu_scaling = cpu.scaling == benchmark::CPUInfo::ENABLED    ? "enabled"
                  : cpu.scaling == benchmark::CPUInfo::DISABLED ? "disabled"
                                                                : "unknown";
  for (const auto& c : cpu.caches)
    m.caches.push_back(
        "L" + std::to_string(c.level) + " " + c.type + " " + human_bytes(c.size) +
        (c.num_sharing > 0 ? " (shared by " + std::to_string(c.num_sharing) + ")" : ""));
  m.load_average = cpu.load_avg;
  return m;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double resident_bytes() {
  std::ifstream in("/proc/self/statm");
  double size = 0, resident = 0;
  in >> size >> resident;
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE));
}

std::string self_command(const std::string& args) {
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return "";
  exe[n] = 0;
  return "'" + std::string(exe) + "' " + args;
}

std::string machine_line(const MachineInfo& m) {
  char buf[512];
  std::string load;
  for (double l : m.load_average) {
    char one[16];
    std::snprintf(one, sizeof one, " %.2f", l);
    load += one;
  }
  std::snprintf(buf, sizeof buf,
                "Machine: %s, %u hardware threads, %.1f GB RAM, %s; %s, %s build; Hamming %s; "
                "load average%s",
                m.cpu_model.c_str(), m.hardware_threads, m.memory_total_mb / 1e3, m.os.c_str(),
                m.compiler.c_str(), m.build_type.c_str(), m.hamming_kernel.c_str(),
                load.empty() ? " unknown" : load.c_str());
  return buf;
}

nlohmann::ordered_json json_number(double v) {
  return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json machine_json(const MachineInfo& m) {
  nlohmann::ordered_json j;
  j["cpu_model"] = m.cpu_model;
  j["hardware_threads"] = m.hardware_threads;
  j["memory_total_mb"] = json_number(m.memory_total_mb);
  j["os"] = m.os;
  j["compiler"] = m.compiler;
  j["build_type"] = m.build_type;
  j["hamming_kernel"] = m.hamming_kernel;
  nlohmann::ordered_json gb;
  gb["num_cpus"] = m.benchmark_cpus;
  gb["mhz_per_cpu"] = json_number(m.benchmark_mhz);
  gb["cpu_scaling"] = m.cpu_scaling;
  gb["caches"] = m.caches;
  nlohmann::ordered_json load = nlohmann::ordered_json::array();
  for (double l : m.load_average) load.push_back(json_number(l));
  gb["load_average"] = std::move(load);
  j["google_benchmark"] = std::move(gb);
  return j;
}

void write_json_file(const std::string& path, const nlohmann::ordered_json& report) {
  write_file_atomically(path, report.dump(2) + "\n");
}

std::vector<std::function<BenchSuite()>>& extra_bench_suites() {
  static std::vector<std::function<BenchSuite()>> suites;
  return suites;
}
}  // namespace seqloc::app
