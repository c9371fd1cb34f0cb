// `seqloc bench scaling` end to end at a tiny size: the JSON holds the machine and every
// measured field with sane values, the table is printed, bad --sizes / --kinds values give
// clear errors; every suite's JSON states the machine; and the Localizer says which queries
// asked the candidate index (what the suite's tracking times are filtered by). No timing
// assertions: the machine is shared.
#include <gtest/gtest.h>

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <random>
#include <string>

#include "engine/localizer.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::CommandRun;
using test::TempDir;

// JSON is YAML (flow style), so yaml-cpp reads the file.
YAML::Node load_json(const std::string& path) { return YAML::LoadFile(path); }

void expect_machine(const YAML::Node& root) {
  const YAML::Node m = root["machine"];
  ASSERT_TRUE(m && m.IsMap());
  EXPECT_FALSE(m["cpu_model"].as<std::string>().empty());
  EXPECT_GE(m["hardware_threads"].as<int>(), 1);
  EXPECT_GT(m["memory_total_mb"].as<double>(), 100.0);
  EXPECT_NE(m["compiler"].as<std::string>().find(__VERSION__), std::string::npos);
  EXPECT_FALSE(m["build_type"].as<std::string>().empty());
  EXPECT_FALSE(m["os"].as<std::string>().empty());
  EXPECT_FALSE(m["hamming_kernel"].as<std::string>().empty());
  const YAML::Node gb = m["google_benchmark"];
  ASSERT_TRUE(gb && gb.IsMap());
  EXPECT_GE(gb["num_cpus"].as<int>(), 1);
  EXPECT_TRUE(gb["load_average"].IsSequence());
}

TEST(BenchScaling, TinyRunWritesEveryMeasuredFieldAndTheMachine) {
  TempDir dir;
  const CommandRun r =
      test::run_seqloc("bench scaling --sizes 1000 --queries 3000 --json out.json", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  // The machine is stated first, then the table with one row per kind.
  EXPECT_EQ(r.out.rfind("Machine: ", 0), 0u) << r.out.substr(0, 200);
  EXPECT_NE(r.out.find("(3000-query stream along the map"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Scaling: accuracy and memory"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1k     binary256"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1k     float256"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("NOT RUN"), std::string::npos);  // the 1M targets

  const YAML::Node j = load_json(dir.file("out.json"));
  EXPECT_EQ(j["suite"].as<std::string>(), "scaling");
  expect_machine(j);
  const YAML::Node s = j["scaling"];
  ASSERT_TRUE(s && s.IsMap());
  EXPECT_EQ(s["dims"].as<int>(), 256);
  EXPECT_EQ(s["stream_queries"].as<int>(), 3000);
  const YAML::Node rows = s["rows"];
  ASSERT_TRUE(rows.IsSequence());
  ASSERT_EQ(rows.size(), 2u);
  for (const YAML::Node& row : rows) {
    const std::string kind = row["kind"].as<std::string>();
    SCOPED_TRACE(kind);
    EXPECT_EQ(row["frames"].as<int>(), 1000);
    EXPECT_EQ(row["approx_index"].as<std::string>().substr(0, kind == "binary" ? 4 : 7),
              kind == "binary" ? "lsh:" : "kdtree:");
    for (const char* time :
         {"graph_median_us", "graph_p95_us", "graph_p99_us", "reloc_exact_median_us",
          "reloc_approx_median_us", "exhaustive_median_us"})
      EXPECT_GT(row[time].as<double>(), 0.0) << time;
    EXPECT_LE(row["graph_median_us"].as<double>(), row["graph_p95_us"].as<double>());
    EXPECT_LE(row["graph_p95_us"].as<double>(), row["graph_p99_us"].as<double>());
    EXPECT_GT(row["speedup_vs_exhaustive"].as<double>(), 0.0);
    EXPECT_NEAR(row["speedup_vs_exhaustive"].as<double>(),
                row["exhaustive_median_us"].as<double>() / row["graph_median_us"].as<double>(),
                1e-3 * row["speedup_vs_exhaustive"].as<double>());
    for (const char* share :
         {"accuracy_online_2", "accuracy_1", "accuracy_2", "exhaustive_accuracy_2",
          "reloc_exact_found", "reloc_approx_found", "relocalizing_share"}) {
      EXPECT_GE(row[share].as<double>(), 0.0) << share;
      EXPECT_LE(row[share].as<double>(), 1.0) << share;
    }
    // The stream is easy: the final path and the exhaustive search find the place, and so
    // does every candidate search on a map this small.
    EXPECT_GE(row["accuracy_2"].as<double>(), 0.9);
    EXPECT_GE(row["shipped_accuracy_2"].as<double>(), 0.9);
    EXPECT_LE(row["accuracy_1"].as<double>(), row["accuracy_2"].as<double>());
    EXPECT_GE(row["exhaustive_accuracy_2"].as<double>(), 0.95);
    EXPECT_GE(row["reloc_exact_found"].as<double>(), 0.95);
    EXPECT_GE(row["reloc_approx_found"].as<double>(), 0.8);
    EXPECT_GT(row["tracking_queries"].as<double>(), 2000.0);
    EXPECT_LE(row["tracking_queries"].as<double>(), 3000.0);
    // Memory: the descriptors alone are 32 B (binary) / 1024 B (float) per frame.
    const double descriptor_bytes = kind == "binary" ? 32.0 : 1024.0;
    EXPECT_GE(row["map_bytes_per_frame"].as<double>(), descriptor_bytes);
    EXPECT_LT(row["map_bytes_per_frame"].as<double>(), descriptor_bytes + 64.0);
    EXPECT_GT(row["approx_index_mb"].as<double>(), 0.0);
    EXPECT_TRUE(row["rss_stream_growth_mb"].IsScalar());
    EXPECT_TRUE(row["rss_peak_growth_mb"].IsScalar());
  }
  // Benchmarks carry their counters, and the targets are listed.
  ASSERT_TRUE(j["benchmarks"].IsSequence());
  ASSERT_EQ(j["benchmarks"].size(), 2u);
  EXPECT_GT(j["benchmarks"][0]["counters"]["graph_median_us"].as<double>(), 0.0);
  ASSERT_TRUE(j["targets"].IsSequence());
  EXPECT_GE(j["targets"].size(), 5u);
}

TEST(BenchScaling, BadSizesAndKindsAreClearErrors) {
  TempDir dir;
  const struct {
    const char* args;
    const char* message;
  } cases[] = {
      {"--sizes 1000,abc", "--sizes: 'abc' is not a frame count"},
      {"--sizes 50", "--sizes: 50 frames is out of range (100 to 2000000)"},
      {"--sizes 10kb", "'10kb' is not a frame count"},
      {"--sizes 1000, --kinds binary", "'' is not a frame count"},
      {"--sizes 1000 --kinds binary,text", "--kinds: 'text' is not a descriptor kind"},
      {"--sizes 1000 --queries 5", "--queries"},
  };
  for (const auto& c : cases) {
    const CommandRun r =
        test::run_seqloc(std::string("bench scaling --json out.json ") + c.args, dir);
    EXPECT_NE(r.code, 0) << c.args;
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << ": " << r.out;
    // Rejected before anything ran.
    EXPECT_EQ(r.out.find("Machine: "), std::string::npos) << c.args << ": " << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("out.json")));
}

TEST(BenchScaling, OnlyTheAskedKindRuns) {
  TempDir dir;
  const CommandRun r =
      test::run_seqloc("bench scaling --sizes 500 --kinds float --queries 500 --json f.json", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const YAML::Node rows = load_json(dir.file("f.json"))["scaling"]["rows"];
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["kind"].as<std::string>(), "float");
  EXPECT_EQ(rows[0]["frames"].as<int>(), 500);
}

// --config: the "shipped" localizer of the suite is the file's (here a candidate index that
// the built-in defaults would not choose for 500 frames); a bad file is refused before any
// case runs, naming the file and the key.
TEST(BenchScaling, TheShippedLocalizerCanBeAConfigFile) {
  TempDir dir;
  std::string text = test::slurp(std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml");
  const std::string from = "  candidate_index: auto\n";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "  candidate_index: lsh:tables=2,key=6,probe=1\n");
  std::ofstream(dir.file("lsh.yaml")) << text;
  const CommandRun r = test::run_seqloc(
      "bench scaling --sizes 500 --kinds binary --queries 500 --config lsh.yaml --json c.json", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("Shipped localizer: lsh.yaml"), std::string::npos) << r.out;
  const YAML::Node s = load_json(dir.file("c.json"))["scaling"];
  EXPECT_NE(s["shipped_config"].as<std::string>().find("lsh.yaml"), std::string::npos);
  ASSERT_EQ(s["rows"].size(), 1u);
  EXPECT_EQ(s["rows"][0]["shipped_index"].as<std::string>().substr(0, 4), "lsh:");

  std::ofstream(dir.file("bad.yaml")) << text << "  speed: 3\n";
  const CommandRun bad = test::run_seqloc(
      "bench scaling --sizes 500 --kinds binary --queries 500 --config bad.yaml", dir);
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("bad.yaml"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("unknown key 'speed'"), std::string::npos) << bad.out;
  EXPECT_EQ(bad.out.find("Scaling:"), std::string::npos) << bad.out;
}

TEST(BenchScaling, EverySuiteStatesTheMachine) {
  TempDir dir;
  const CommandRun r = test::run_seqloc(
      "bench kernels --benchmark_filter=^ldb --benchmark_min_time=0.01 --json k.json", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("Machine: ", 0), 0u) << r.out.substr(0, 200);
  const YAML::Node j = load_json(dir.file("k.json"));
  EXPECT_EQ(j["suite"].as<std::string>(), "kernels");
  expect_machine(j);
}

// `bench map` measures the load a command pays in a fresh child process of seqloc-bench;
// the child was once started as "seqloc-bench bench map ...", which it refused, and the
// fresh-process rows were silently missing (-1).
TEST(BenchScaling, MapBenchMeasuresTheLoadInAFreshProcess) {
  TempDir dir;
  const CommandRun r =
      test::run_seqloc("bench map --sizes 2000 --sequences 2 --skip-kdtree --json m.json", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const YAML::Node j = load_json(dir.file("m.json"));
  expect_machine(j);
  bool found = false;
  for (const auto& kv : j) {
    if (!kv.second.IsSequence()) continue;
    for (const auto& row : kv.second) {
      if (!row["fresh_load_s"]) continue;
      found = true;
      EXPECT_GT(row["fresh_load_s"].as<double>(), 0.0) << r.out;
      EXPECT_GE(row["fresh_rss_bytes_per_frame"].as<double>(), 0.0) << r.out;
    }
  }
  EXPECT_TRUE(found) << r.out;
}

// The tracking times of the suite are those of queries that did not ask the candidate
// index; the Localizer reports which did.
TEST(BenchScaling, LocalizerSaysWhenItAskedTheCandidateIndex) {
  const DescriptorMatrix codes = test::random_codes(300, 256, 5);
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Binary;
  spec.dims = 256;
  spec.method = "external";
  Map map(spec);
  SequenceParts parts;
  parts.name = "s";
  parts.descriptors = codes.clone();
  map.add_sequence(Sequence(std::move(parts)));
  LocalizerConfig config;
  config.search.relocalization_interval = 0;
  config.search.non_match_cost = -1.0f;
  Localizer loc(map, config);
  std::vector<bool> asked;
  for (std::size_t q = 0; q < 40; ++q)
    asked.push_back(loc.localize(codes, 100 + q).candidates_searched);
  EXPECT_TRUE(asked[0]);  // no node yet
  std::size_t later = 0;
  for (std::size_t q = 20; q < 40; ++q) later += asked[q];
  EXPECT_EQ(later, 0u);  // tracking the map's own frames: never lost, never asked

  config.search.relocalization_interval = 2;
  Localizer every(map, config);
  for (std::size_t q = 0; q < 10; ++q)
    EXPECT_EQ(every.localize(codes, 100 + q).candidates_searched, q % 2 == 0) << q;
}

}  // namespace
}  // namespace seqloc

namespace seqloc {
namespace {

// The bench reports are written by nlohmann::json: Python's json module reads them (strict
// JSON: no NaN, no trailing commas), with the members in the order the readers know.
TEST(BenchJson, PythonsJsonReadsTheReportsWithTheirFieldsInOrder) {
  test::TempDir dir;
  const test::CommandRun k = test::run_seqloc(
      "bench kernels --benchmark_filter=^ldb --benchmark_min_time=0.01 --json k.json", dir);
  ASSERT_EQ(k.code, 0) << k.out;
  const test::CommandRun m =
      test::run_seqloc("bench map --sizes 1000 --sequences 2 --skip-kdtree --json m.json", dir);
  ASSERT_EQ(m.code, 0) << m.out;
  std::ofstream(dir.file("check.py")) << R"(import json, sys

def strict(path):
    def no_constant(c):
        raise ValueError(path + ": " + c + " is not JSON")
    with open(path) as f:
        return json.load(f, parse_constant=no_constant)

machine = ["cpu_model", "hardware_threads", "memory_total_mb", "os", "compiler", "build_type",
           "hamming_kernel", "google_benchmark"]
k = strict("k.json")
assert list(k) == ["suite", "machine", "hamming_kernels", "hamming_auto", "benchmarks", "targets"], list(k)
assert k["suite"] == "kernels"
assert list(k["machine"]) == machine, list(k["machine"])
assert list(k["machine"]["google_benchmark"]) == ["num_cpus", "mhz_per_cpu", "cpu_scaling", "caches", "load_average"]
assert k["machine"]["hardware_threads"] >= 1 and isinstance(k["machine"]["hardware_threads"], int)
assert k["hamming_auto"] in k["hamming_kernels"]
assert len(k["benchmarks"]) >= 1
for b in k["benchmarks"]:
    assert list(b) == ["name", "aggregate", "label", "iterations", "real_time_ns", "cpu_time_ns",
                       "items_per_second", "counters"], list(b)
    assert b["name"].startswith("ldb") and isinstance(b["iterations"], int) and b["cpu_time_ns"] > 0
for t in k["targets"]:
    assert list(t) == ["target", "unit", "wanted", "measured", "result"], list(t)
    assert t["result"] in ("PASS", "MISS", "NOT RUN")
    assert (t["measured"] is None) == (t["result"] == "NOT RUN")
m = strict("m.json")
assert list(m) == ["suite", "machine", "sequences", "sizes"], list(m)
assert m["suite"] == "map" and m["sequences"] == 2 and list(m["machine"]) == machine
row = m["sizes"][0]
assert list(row)[:5] == ["frames", "build_s", "correspondences_grid_s", "correspondences_kdtree_s", "indexes_agree"]
assert row["frames"] == 1000 and isinstance(row["indexes_agree"], bool) and row["fresh_load_s"] > 0
print("ok")
)";
  const std::string cmd = "cd '" + dir.path().string() + "' && /usr/bin/python3 check.py > py.txt 2>&1";
  const int status = std::system(cmd.c_str());
  EXPECT_EQ(status, 0) << test::slurp(dir.file("py.txt"));
  EXPECT_EQ(test::slurp(dir.file("py.txt")), "ok\n");
}

}  // namespace
}  // namespace seqloc
