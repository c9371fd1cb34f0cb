// `seqloc eval` end to end on synthetic drives: a two-sequence map (day, dusk), a rain
// query with ground truth from its poses (within 10 m, widened to map places); every
// method runs, and every output file is written with the numbers in it.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

using test::CommandRun;
CommandRun run(const std::string& args, const test::TempDir& dir) {
  return test::run_seqloc(args, dir);
}

TEST(EvalCli, EveryMethodOnSyntheticDrives) {
  test::TempDir dir;
  ASSERT_EQ(run("synth --out drives --seed 5 --traversals day,dusk,rain --frames 120", dir).code,
            0);
  const CommandRun b = run("build-map --config '" + kConfig +
                               "' --drive day=drives/day --poses drives/day/poses.csv"
                               " --drive dusk=drives/dusk --poses drives/dusk/poses.csv --out map",
                           dir);
  ASSERT_EQ(b.code, 0) << b.out;
  const CommandRun e = run("eval --map map --query drives/rain --config '" + kConfig +
                               "' --gt drives/rain/poses.csv --gt-radius 10 --gt-places"
                               " --ablem-length 10 --sweep-points 5 --out report",
                           dir);
  ASSERT_EQ(e.code, 0) << e.out;
  for (const char* f : {"report.json", "metrics.csv", "curves.csv", "answers.csv", "summary.md",
                        "pr.png", "accuracy.png", "matrix.png"})
    EXPECT_TRUE(std::filesystem::exists(dir.file(std::string("report/") + f))) << f;
  const std::string json = test::slurp(dir.file("report/report.json"));
  for (const char* m : {"\"graph\"", "\"exact\"", "\"fi\"", "\"ablem\"", "\"seqslam\"",
                        "\"lazy_vs_exact\"", "\"recall_at_100_precision\"", "\"p99\""})
    EXPECT_NE(json.find(m), std::string::npos) << m;
  const std::string csv = test::slurp(dir.file("report/metrics.csv"));
  EXPECT_NE(csv.find("graph,best_accuracy,"), std::string::npos);
  EXPECT_NE(csv.find("fi,recall_at_5_miss,"), std::string::npos);
  // The searches rank their hypotheses too: Recall@20 is a number, not null.
  for (const std::string m : {"graph", "exact"}) {
    const std::size_t at = csv.find(m + ",recall_at_20_drop,");
    ASSERT_NE(at, std::string::npos) << m;
    const double r20 = std::stod(csv.substr(at + m.size() + 19));
    EXPECT_GT(r20, 0.5) << m;
  }
  EXPECT_NE(test::slurp(dir.file("report/summary.md")).find("| graph |"), std::string::npos);
  // A smaller cost-matrix picture as JPEG.
  const CommandRun j = run("eval --map map --query drives/rain --config '" + kConfig +
                               "' --gt drives/rain/poses.csv --gt-radius 10 --methods fi"
                               " --matrix-side 64 --matrix-jpeg --out rj",
                           dir);
  ASSERT_EQ(j.code, 0) << j.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("rj/matrix.jpg")));
  EXPECT_FALSE(std::filesystem::exists(dir.file("rj/matrix.png")));
  EXPECT_NE(test::slurp(dir.file("rj/summary.md")).find("matrix.jpg"), std::string::npos);
  // Errors name what is wrong.
  const CommandRun bad = run("eval --map map --query drives/rain --methods fi,magic --out r2", dir);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("magic"), std::string::npos) << bad.out;
  const CommandRun nogt = run("eval --map map --query drives/rain --gt nothere.csv --out r3", dir);
  EXPECT_EQ(nogt.code, 1);
  EXPECT_NE(nogt.out.find("nothere.csv"), std::string::npos) << nogt.out;
}

}  // namespace
}  // namespace seqloc

namespace seqloc {
namespace {

// FAB-MAP in the harness: a small model trained on the map drive's images, then fabmap and
// fabmap-group beside fi in one eval run; every number lands in the report.
TEST(EvalCli, FabMapMethodsRunInTheHarness) {
  test::TempDir dir;
  ASSERT_EQ(run("synth --out d --seed 5 --traversals day,rain --frames 60", dir).code, 0);
  std::string cfg = test::slurp(std::string(SEQLOC_SOURCE_DIR) + "/configs/fabmap.yaml");
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"upscale: 2.0", "upscale: 1.0"}, {"max_features: 300", "max_features: 100"},
           {"words: 1000", "words: 64"}}) {
    const std::size_t at = cfg.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    cfg.replace(at, from.size(), to);
  }
  std::ofstream(dir.file("fab.yaml")) << cfg;
  ASSERT_EQ(run("fabmap train --images d/day --config fab.yaml --out m.fabmap", dir).code, 0);
  ASSERT_EQ(run("build-map --config '" + kConfig + "' --drive day=d/day --poses d/day/poses.csv --out map", dir).code, 0);
  const std::string common = "eval --map map --query d/rain --config '" + kConfig +
                             "' --gt d/rain/poses.csv --gt-radius 10 ";
  const CommandRun e = run(common + "--methods fi,fabmap,fabmap-group,graph-fabmap --fabmap-model m.fabmap "
                                    "--fabmap-config fab.yaml --fabmap-group 3:2 --out r",
                           dir);
  ASSERT_EQ(e.code, 0) << e.out;
  const std::string csv = test::slurp(dir.file("r/metrics.csv"));
  for (const std::string m : {"fabmap", "fabmap-group", "graph-fabmap"}) {
    const std::size_t at = csv.find(m + ",best_accuracy,");
    ASSERT_NE(at, std::string::npos) << m;
    // Far above chance (one frame of 60, +-10 m is a few frames).
    EXPECT_GT(std::stod(csv.substr(at + m.size() + 15)), 0.2) << m;
  }
  EXPECT_NE(test::slurp(dir.file("r/summary.md")).find("| fabmap-group |"), std::string::npos);
  // Without a model, or with a bad grouping, a clear message.
  const CommandRun nomodel = run(common + "--methods fabmap --out r2", dir);
  EXPECT_NE(nomodel.code, 0);
  EXPECT_NE(nomodel.out.find("--fabmap-model"), std::string::npos) << nomodel.out;
  const CommandRun badgroup = run(common + "--methods fabmap --fabmap-model m.fabmap --fabmap-config fab.yaml "
                                           "--fabmap-group 2:5 --out r3",
                                  dir);
  EXPECT_NE(badgroup.code, 0);
  EXPECT_NE(badgroup.out.find("--fabmap-group"), std::string::npos) << badgroup.out;
}

}  // namespace
}  // namespace seqloc
