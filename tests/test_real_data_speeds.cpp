// The speed model (configs/default.yaml) end to end through the command line on the real
// Nordland images in ../shared/data: the winter drive played at speeds 0.5 - 3 against the
// summer map, and the whole winter drive against a map of summer frames 1-1200 (the rest is
// off the map), each with its confidence calibrated. Thresholds a little under the measured
// numbers (docs/graph-search.md).
// Skips when ../shared is absent.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "eval/eval_truth.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

struct Row {
  bool real = false;
  long frame = -1;
  double confidence = 0;
};

// The online answers of a results CSV (query,sequence,frame,state,...).
std::vector<Row> read_answers(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<std::string> cells;
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    Row r;
    r.real = cells.size() > 3 && cells[3] == "real";
    if (cells.size() > 2 && !cells[2].empty()) r.frame = std::stol(cells[2]);
    if (cells.size() >= 9 && !cells[8].empty()) r.confidence = std::stod(cells[8]);
    rows.push_back(r);
  }
  return rows;
}

// The confidence is calibrated: expected calibration error over 10 bins at most 0.05, and
// every bin of at least 100 answers within 0.1 of its share right.
void expect_calibrated(const std::vector<Row>& rows, const std::vector<bool>& right,
                       const std::string& what) {
  double ece = 0;
  for (int b = 0; b < 10; ++b) {
    double n = 0, conf = 0, ok = 0;
    for (std::size_t q = 0; q < rows.size(); ++q) {
      if (std::min(9, static_cast<int>(rows[q].confidence * 10)) != b) continue;
      n += 1;
      conf += rows[q].confidence;
      ok += right[q];
    }
    if (n == 0) continue;
    const double gap = std::abs(conf - ok) / n;
    ece += gap * n / static_cast<double>(rows.size());
    if (n >= 100) {
      EXPECT_LE(gap, 0.1) << what << ", confidence bin " << b;
    }
  }
  std::printf("%s: expected calibration error %.3f\n", what.c_str(), ece);
  EXPECT_LE(ece, 0.05) << what;
}

void write_list(const std::string& path, const std::vector<std::string>& images) {
  std::ofstream out(path);
  for (const auto& p : images) out << p << "\n";
}

TEST(RealData, SpeedModelHoldsEverySpeedAndAnswersNoMatchOffTheMap) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  test::TempDir dir;
  const auto summer = list_images(base + "/summer");
  const auto winter = list_images(base + "/winter");
  ASSERT_EQ(summer.size(), winter.size());
  write_list(dir.file("summer1200.txt"),
             std::vector<std::string>(summer.begin(), summer.begin() + 1200));
  ASSERT_EQ(test::run_seqloc("build-map --config '" + kConfig + "' --drive summer='" + base +
                                 "/summer' --out map",
                             dir)
                .code,
            0);
  ASSERT_EQ(test::run_seqloc("build-map --config '" + kConfig +
                                 "' --drive summer=summer1200.txt --out map1200",
                             dir)
                .code,
            0);

  // Measured: 0.982 / 0.971 / 0.979 / 0.963 / 0.958.
  const std::vector<std::pair<double, double>> speeds = {
      {1.0, 0.975}, {0.5, 0.965}, {1.5, 0.97}, {2.0, 0.95}, {3.0, 0.945}};
  for (const auto& [s, bar] : speeds) {
    std::vector<std::string> images;
    std::vector<long> truth;
    for (std::size_t k = 0;; ++k) {
      const std::size_t f = static_cast<std::size_t>(std::floor(static_cast<double>(k) * s));
      if (f >= winter.size()) break;
      images.push_back(winter[f]);
      truth.push_back(static_cast<long>(f));
    }
    const std::string list = "q" + std::to_string(static_cast<int>(s * 10)) + ".txt";
    write_list(dir.file(list), images);
    const auto r = test::run_seqloc(
        "localize --map map --query " + list + " --config '" + kConfig + "' --out r.csv", dir);
    ASSERT_EQ(r.code, 0) << r.out;
    const auto rows = read_answers(dir.file("r.csv"));
    ASSERT_EQ(rows.size(), truth.size());
    std::size_t right = 0, sure = 0, sure_right = 0;
    std::vector<bool> ok(rows.size());
    for (std::size_t q = 0; q < rows.size(); ++q) {
      ok[q] = rows[q].real && std::labs(rows[q].frame - truth[q]) <= 1;
      right += ok[q];
      sure += rows[q].confidence >= 0.99;
      sure_right += rows[q].confidence >= 0.99 && ok[q];
    }
    const double acc = static_cast<double>(right) / static_cast<double>(rows.size());
    std::printf("speed %.1f: online accuracy %.3f; %zu answers of confidence >= 0.99, %zu right\n",
                s, acc, sure, sure_right);
    EXPECT_GE(acc, bar) << "speed " << s;
    char name[32];
    std::snprintf(name, sizeof name, "speed %.1f", s);
    expect_calibrated(rows, ok, name);
    if (s == 1.0) {
      // Ranking at speed 1: the answers of confidence >= 0.99 are all right and most answers
      // (measured 1742 of 1788).
      EXPECT_EQ(sure_right, sure);
      EXPECT_GE(static_cast<double>(sure), 0.9 * static_cast<double>(rows.size()));
    }
  }

  // Off the map: measured on-map right 0.973, off-map answered "no match" 0.973.
  const auto r = test::run_seqloc("localize --map map1200 --query '" + base +
                                      "/winter' --config '" + kConfig + "' --out off.csv",
                                  dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto rows = read_answers(dir.file("off.csv"));
  ASSERT_EQ(rows.size(), winter.size());
  std::size_t on_right = 0, off_hidden = 0;
  std::vector<bool> ok(rows.size());
  for (std::size_t q = 0; q < rows.size(); ++q) {
    ok[q] = q < 1200 ? rows[q].real && std::labs(rows[q].frame - static_cast<long>(q)) <= 1
                     : !rows[q].real;
    (q < 1200 ? on_right : off_hidden) += ok[q];
  }
  expect_calibrated(rows, ok, "map of summer 1-1200");
  const double on = on_right / 1200.0;
  const double off = static_cast<double>(off_hidden) / static_cast<double>(rows.size() - 1200);
  std::printf("map of summer 1-1200: on-map right %.3f, off-map \"no match\" %.3f\n", on, off);
  EXPECT_GE(on, 0.965);
  EXPECT_GE(off, 0.95);

  // The same with a local-contrast window of 10, where the best path's node costs do not
  // rise off the map: the gate's background trigger is what asks for the candidates there
  // (measured 0.971 "no match"; without the trigger 0.000).
  std::string text = test::slurp(kConfig);
  const std::string from = "  normalisation_window: 16\n";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "  normalisation_window: 10\n");
  std::ofstream(dir.file("w10.yaml")) << text;
  const auto r10 = test::run_seqloc(
      "localize --map map1200 --query '" + base + "/winter' --config w10.yaml --out w10.csv", dir);
  ASSERT_EQ(r10.code, 0) << r10.out;
  const auto rows10 = read_answers(dir.file("w10.csv"));
  ASSERT_EQ(rows10.size(), winter.size());
  std::size_t hidden10 = 0;
  for (std::size_t q = 1200; q < rows10.size(); ++q) hidden10 += !rows10[q].real;
  const double off10 =
      static_cast<double>(hidden10) / static_cast<double>(rows10.size() - 1200);
  std::printf("window 10: off-map \"no match\" %.3f\n", off10);
  EXPECT_GE(off10, 0.95);
}

// The Corridor (../shared/data/corridor): not below the constant-speed model's best
// accuracy, 0.883. With a local-contrast window of 10 the speed model gave 0.802 (hence
// normalisation_window 16 in configs/default.yaml).
TEST(RealData, SpeedModelOnTheCorridorKeepsTheDefaultsAccuracy) {
  const std::string base = test::shared_dir() + "/data/corridor";
  if (!std::filesystem::exists(base + "/ref")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  test::TempDir dir;
  ASSERT_EQ(test::run_seqloc("build-map --config '" + kConfig + "' --drive ref='" + base +
                                 "/ref' --out map",
                             dir)
                .code,
            0);
  const auto e = test::run_seqloc("eval --map map --query '" + base + "/query' --config '" +
                                      kConfig + "' --gt '" + base +
                                      "/ground_truth.csv' --methods graph,exact --out ev",
                                  dir);
  ASSERT_EQ(e.code, 0) << e.out;
  const YAML::Node report = YAML::LoadFile(dir.file("ev/report.json"));  // JSON is YAML
  for (const std::string m : {"graph", "exact"}) {
    const YAML::Node best = report["methods"][m]["best_accuracy"];
    ASSERT_TRUE(best.IsDefined()) << m;
    const double acc = best.as<double>();
    std::printf("Corridor, %s: best accuracy %.3f\n", m.c_str(), acc);
    EXPECT_GE(acc, 0.875) << m;  // measured 0.883 (graph and exact)
  }
}

// The synthetic 2000 x 10,000 similarity matrix of `seqloc synth matrix` (speed U(0.8, 1.2)
// in segments, queries 800-999 off the map, then the path resumes at reference 6000).
// Measured 1993 of 2000 right (196 of the 200 off-map queries "no match": the fit chart
// hides from the 4th off-map query on; without it 1943 and 148), the first right answer at
// the return itself (query 1000): the true frame stands out and enters without
// relocalization_cost (standout_entry; without it 1991, back at 1002). The target:
// 1990.
struct SyntheticRun {
  std::size_t right = 0, hidden_off = 0, first_back = 0;
};
// `seqloc synth matrix --seed SEED`, localized with configs/default.yaml (or the config
// text `config`): right answers (off the map: "no match"), off-map queries hidden, the first
// right answer from query 1000 on.
void synthetic_run(unsigned seed, SyntheticRun* out, const std::string& config = "") {
  test::TempDir dir;
  ASSERT_EQ(test::run_seqloc("synth matrix --out sm --seed " + std::to_string(seed), dir).code, 0);
  std::string config_path = kConfig;
  if (!config.empty()) {
    std::ofstream(dir.file("c.yaml")) << config;
    config_path = dir.file("c.yaml");
  }
  const auto r = test::run_seqloc("localize --matrix sm/similarity.npy --matrix-values similarity "
                                  "--config '" + config_path + "' --out r.csv",
                                  dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto rows = read_answers(dir.file("r.csv"));
  ASSERT_EQ(rows.size(), 2000u);
  // The matrix's truth as `seqloc eval` reads it (an empty set: off the map).
  const GroundTruth truth = truth_from_csv(dir.file("sm/truth.csv"), 0, 10'000, rows.size());
  std::size_t right = 0, hidden_off = 0, first_back = 0;
  for (std::size_t q = 0; q < rows.size(); ++q) {
    const bool off = !truth.has_match(q);
    const bool ok = off ? !rows[q].real
                        : rows[q].real &&
                              truth.correct(q, FrameRef{0, static_cast<std::uint32_t>(rows[q].frame)});
    right += ok;
    hidden_off += off && !rows[q].real;
    if (q >= 1000 && ok && first_back == 0) first_back = q;
  }
  std::printf("synthetic matrix, seed %u: %zu of 2000 right, %zu of 200 off-map \"no match\", "
              "back at %zu\n",
              seed, right, hidden_off, first_back);
  *out = SyntheticRun{right, hidden_off, first_back};
}

TEST(SyntheticMatrix, SpeedModelFollowsTheDriveAndItsReturn) {
  SyntheticRun r;
  synthetic_run(1, &r);
  if (HasFatalFailure()) return;
  EXPECT_GE(r.right, 1985u);
  EXPECT_GE(r.hidden_off, 190u);
  // The bar: a right answer within 3 queries of the return (1000, 1001, 1002).
  // Without the gate's "no match" trigger: 1003.
  EXPECT_GE(r.first_back, 1000u);
  EXPECT_LE(r.first_back, 1002u);
}

// Another seed of the same generator, not looked at while the fit chart was built: measured
// 1990 of 2000 right, 196 of 200 hidden, back at 1001. Without standout_entry 1985, back at
// 1006: the candidate entered relocalization_cost behind the path that runs on through the
// background.
TEST(SyntheticMatrix, SpeedModelOnAnotherSeed) {
  SyntheticRun r;
  synthetic_run(3, &r);
  if (HasFatalFailure()) return;
  EXPECT_GE(r.right, 1985u);
  EXPECT_GE(r.hidden_off, 190u);
  EXPECT_GE(r.first_back, 1000u);
  EXPECT_LE(r.first_back, 1002u);  // the 3 queries
}

// The contrast with the frame left out of its own window (contrast_leave_one_out, off in
// the default): counted in, the true frame's contrast cannot pass -sqrt(16) = -4 (measured
// -3.4 here), against a path through the background's -1.5, and the return and the entry
// into the detour take longer. Seed 2, measured: left out 1996 of 2000 right, back at 1001;
// counted in (the default) 1987, back at 1002.
TEST(SyntheticMatrix, TheLeftOutContrastComesBackSooner) {
  SyntheticRun left_out, counted_in;
  synthetic_run(2, &counted_in);
  if (HasFatalFailure()) return;
  std::string text = test::slurp(kConfig);
  const std::string from = "  contrast_leave_one_out: false\n";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "  contrast_leave_one_out: true\n");
  synthetic_run(2, &left_out, text);
  if (HasFatalFailure()) return;
  EXPECT_GE(left_out.right, 1990u);
  EXPECT_GE(left_out.right, counted_in.right + 5);
  EXPECT_LE(left_out.first_back, 1002u);
  EXPECT_LE(counted_in.first_back, 1002u);
}

}  // namespace
}  // namespace seqloc
