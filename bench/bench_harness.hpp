#pragma once
// The harness shared by the `seqloc bench` suites (cmd_bench.cpp runs them): a suite is a
// set of Google Benchmark benchmarks plus the targets it is measured against, reported as
// ratios or rates measured in the same run. A suite in its own file registers itself with
// a static RegisterBenchSuite.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace CLI {
class App;
}

namespace seqloc::app {

struct Measurement {
  std::string name;       // benchmark name without the aggregate suffix
  std::string aggregate;  // "" for a plain run, else "mean", "median", ...
  double real_ns = 0;     // wall time per iteration
  double cpu_ns = 0;
  std::int64_t iterations = 0;
  double items_per_second = 0;  // 0 when the benchmark counts no items
  std::string label;
  std::map<std::string, double> counters;  // user counters (state.counters)
};

// The measurement of one benchmark: the median over repetitions when there were some.
class Results {
 public:
  explicit Results(std::vector<Measurement> all) : all_(std::move(all)) {}

  const Measurement* find(const std::string& name) const {
    const Measurement* plain = nullptr;
    for (const Measurement& m : all_) {
      if (m.name != name) continue;
      if (m.aggregate == "median") return &m;
      if (m.aggregate.empty()) plain = &m;
    }
    return plain;
  }
  const std::vector<Measurement>& all() const { return all_; }

 private:
  std::vector<Measurement> all_;
};

struct Target {
  // Speedup: time(slow) / time(fast) >= wanted. Rate: items per second of `fast` >= wanted.
  // AtMost / AtLeast: counter `slow` of benchmark `fast` <= / >= wanted (a ratio or a
  // size the benchmark measured within its own run, e.g. end-of-stream / start time).
  // RatioAtMost: counter `counter` of benchmark `fast` / the same counter of benchmark
  // `slow` <= wanted (e.g. time per query at 1M frames / at 1k frames).
  enum class Kind { Speedup, Rate, AtMost, AtLeast, RatioAtMost };
  std::string what;
  Kind kind;
  std::string fast;
  std::string slow;
  double wanted;
  std::string unit;          // printed after the numbers ("x", "images/s")
  std::string counter = {};  // RatioAtMost only
};

struct TargetOutcome {
  const Target* target;
  bool measured;
  double value;
  bool pass;
};

struct BenchSuite {
  std::string name;
  std::string description;
  // Registers the suite's benchmarks (with benchmark::RegisterBenchmark) for one run.
  std::function<void()> register_benchmarks;
  // Prints the suite's own tables from the results (may be empty).
  std::function<void(const Results&, std::ostream&)> summary;
  std::vector<Target> targets;
  // Adds the suite's own options to its subcommand (may be empty); they are parsed before
  // register_benchmarks runs.
  std::function<void(CLI::App&)> add_options;
  // Adds the suite's own members to the JSON report (after "suite" and "machine"; may be
  // empty).
  std::function<void(const Results&, nlohmann::ordered_json&)> json;
};

// The machine a run measured, as every suite states it (bench/cmd_bench.cpp).
struct MachineInfo {
  std::string cpu_model;          // /proc/cpuinfo "model name"
  unsigned hardware_threads = 0;  // std::thread::hardware_concurrency()
  double memory_total_mb = 0;     // /proc/meminfo MemTotal
  std::string os;                 // uname: system, release, machine
  std::string compiler;           // compiler name and __VERSION__
  std::string build_type;         // CMAKE_BUILD_TYPE, and whether asserts are compiled in
  std::string hamming_kernel;     // the kernel the Auto choice resolves to here
  // Google Benchmark's own view (benchmark::CPUInfo).
  int benchmark_cpus = 0;
  double benchmark_mhz = 0;
  std::string cpu_scaling;          // "enabled", "disabled", "unknown"
  std::vector<std::string> caches;  // "L1 Data 32 KiB (x2)"
  std::vector<double> load_average;
};
MachineInfo describe_machine();
// One line for the top of a suite's output.
std::string machine_line(const MachineInfo& m);
// The machine as a JSON object (the "machine" member of every suite's report).
nlohmann::ordered_json machine_json(const MachineInfo& m);
// A JSON number, or null when not finite (JSON has no NaN or infinity; nlohmann would
// write null for them too, this says so where the value is made).
nlohmann::ordered_json json_number(double v);
// Writes a report as indented JSON text (temp file, then rename); a seqloc::Error naming
// the file when it cannot.
void write_json_file(const std::string& path, const nlohmann::ordered_json& report);

// Seconds on the steady clock since t0.
double seconds_since(std::chrono::steady_clock::time_point t0);
// This process's resident set size in bytes (/proc/self/statm, second field, in pages).
double resident_bytes();

// The shell command that runs this program (seqloc-bench) again with `args` ("map
// --measure-load DIR"): a fresh process for load measurements. seqloc-bench puts the
// "bench" of `seqloc bench` in front itself, so `args` must not start with it. Empty when
// the program's path cannot be read.
std::string self_command(const std::string& args);

// Suites defined in other files, added after the ones of cmd_bench.cpp.
std::vector<std::function<BenchSuite()>>& extra_bench_suites();
struct RegisterBenchSuite {
  explicit RegisterBenchSuite(std::function<BenchSuite()> make) {
    extra_bench_suites().push_back(std::move(make));
  }
};

}  // namespace seqloc::app
