// Choosing the non-match cost (eval/calibrate.hpp, `seqloc calibrate`): the blind choice
// on hand-made cost samples whose answers are worked out here, the sweep with ground truth
// against independent runs of the search, and the command end to end.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "engine/localizer_config.hpp"
#include "eval/calibrate.hpp"
#include "eval/eval_baselines.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

constexpr std::size_t kBits = 256;

// J(m) = (1 - pi) F_on(m) + pi (1 - F_off(m)) at the hand-made samples below:
//   on = {-2, -1, 0.5}, off = {0, 1, 2}
//   m:      -2    -1     0     0.5    1     2
//   F_on:  1/3   2/3   2/3    1      1     1
//   1-F_off: 1    1    2/3   2/3    1/3    0
TEST(CalibrateBlind, HandMadeSamplesPiHalf) {
  const BlindChoice c = choose_m_without_truth({-2, -1, 0.5}, {0, 1, 2}, 0.5);
  // J = 0.8333 at -1 and at 0.5 (tie): the first one; J drops at the next cost, 0, so the
  // chosen m is the middle of [-1, 0).
  EXPECT_DOUBLE_EQ(c.m, -0.5);
  EXPECT_NEAR(c.at.objective, 0.5 * 2.0 / 3.0 + 0.5, 1e-12);
  EXPECT_NEAR(c.at.answered_on, 2.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(c.at.hidden_off, 1.0);
  // Pairs on < off: -2 and -1 beat all three; 0.5 beats 1 and 2: 8 of 9.
  EXPECT_NEAR(c.separation, 8.0 / 9.0, 1e-12);
}

TEST(CalibrateBlind, HandMadeSamplesFewOffMap) {
  // pi = 0.2: J(-1) = 0.8*2/3 + 0.2 = 0.7333, J(0.5) = 0.8 + 0.2*2/3 = 0.9333,
  // J(1) = 0.8 + 0.2/3 = 0.8667: best at 0.5, next cost 1 -> m = 0.75.
  const BlindChoice c = choose_m_without_truth({0.5, -2, -1}, {2, 0, 1}, 0.2);
  EXPECT_DOUBLE_EQ(c.m, 0.75);
  EXPECT_NEAR(c.at.objective, 0.8 + 0.2 * 2.0 / 3.0, 1e-12);
  // The curve: one point below every cost (nothing answered: J = pi), then each cost.
  ASSERT_EQ(c.curve.size(), 7u);
  EXPECT_NEAR(c.curve.front().objective, 0.2, 1e-12);
  EXPECT_DOUBLE_EQ(c.curve.back().m, 2.0);
}

TEST(CalibrateBlind, TiesAndIdenticalSamplesAndErrors) {
  // The same costs on and off: nothing separates them (0.5), and with pi = 0.5 every m
  // gives J = 0.5.
  const BlindChoice same = choose_m_without_truth({1, 2, 3}, {1, 2, 3}, 0.5);
  EXPECT_DOUBLE_EQ(same.separation, 0.5);
  EXPECT_DOUBLE_EQ(same.at.objective, 0.5);
  EXPECT_THROW(choose_m_without_truth({}, {1}, 0.1), Error);
  EXPECT_THROW(choose_m_without_truth({1}, {std::nan("")}, 0.1), Error);
  EXPECT_THROW(choose_m_without_truth({1}, {2}, 1.5), Error);
}

// A map of random codes; the drive revisits frames 100.. with a fifth of the bits flipped,
// leaves the map for `off` queries (fresh random codes, no match), then revisits again.
struct World {
  Map map;
  DescriptorMatrix queries;
  GroundTruth truth;
};
World make_world(std::size_t off, std::uint64_t seed) {
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Binary;
  spec.dims = kBits;
  spec.method = "external";
  World w{Map(spec), DescriptorMatrix::binary(160 + off, kBits), {}};
  const DescriptorMatrix ref = test::random_codes(800, kBits, seed);
  const DescriptorMatrix noise = test::random_codes(off, kBits, seed + 1);
  std::mt19937_64 rng(seed + 2);
  std::size_t q = 0;
  auto revisit = [&](std::size_t first, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i, ++q) {
      for (std::size_t k = 0; k < 4; ++k)
        w.queries.mutable_code(q)[k] = ref.code(first + i)[k] ^ (rng() & rng() & (rng() | rng()));
      std::vector<FrameRef> m;
      for (std::size_t j = first + i - 1; j <= first + i + 1; ++j)
        m.push_back({0, static_cast<std::uint32_t>(j)});
      w.truth.matches.push_back(m);
    }
  };
  revisit(100, 80);
  for (std::size_t i = 0; i < off; ++i, ++q) {
    std::copy(noise.code(i), noise.code(i) + 4, w.queries.mutable_code(q));
    w.truth.matches.push_back({});
  }
  revisit(400, 80);
  w.truth.rule = "test";
  SequenceParts p;
  p.name = "ref";
  p.descriptors = ref.clone();
  w.map.add_sequence(Sequence(std::move(p)));
  return w;
}

// The constant-speed model without the off-map decision: m alone hides a query here, so
// m = 10^6 never hides one (the default model's off_map_margin would hide the stretch at
// any m).
LocalizerConfig m_only() {
  LocalizerConfig c;
  c.search = SearchConfig{};
  return c;
}

double accuracy_at(const World& w, double m, SweptSearch s = SweptSearch::Graph) {
  LocalizerConfig c = m_only();
  c.search.non_match_cost = static_cast<float>(m);
  const MethodRun r = s == SweptSearch::Graph ? run_graph(w.map, w.queries, c) : run_exact(w.map, w.queries, c);
  return accuracy_counts(w.truth, r.decided).accuracy();
}

TEST(CalibrateTruth, BestPointIsTheBestOfIndependentRuns) {
  const World w = make_world(40, 11);
  TruthCalibrationOptions o;
  o.points = 6;
  o.refine_points = 3;
  std::size_t calls = 0, last_total = 0;
  const TruthCalibration t = calibrate_with_truth(
      w.map, w.queries, m_only(), w.truth, o,
      [&](std::size_t done, std::size_t total) {
        ++calls;
        last_total = total;
        EXPECT_LE(done, total);
      });
  ASSERT_GE(t.curve.points.size(), 6u);
  EXPECT_GT(calls, 1u);
  EXPECT_EQ(t.runs, t.curve.points.size());  // the configured m is not run twice
  EXPECT_LE(t.runs, last_total);
  // Ascending m, and every point is what a separate run of the search gives at that m.
  for (std::size_t i = 0; i + 1 < t.curve.points.size(); ++i)
    EXPECT_LT(t.curve.points[i].m, t.curve.points[i + 1].m);
  double top = 0;
  for (const AccuracyPoint& p : t.curve.points) {
    EXPECT_DOUBLE_EQ(p.counts.accuracy(), accuracy_at(w, p.m)) << "m = " << p.m;
    top = std::max(top, p.counts.accuracy());
  }
  EXPECT_DOUBLE_EQ(t.range.best_accuracy, top);
  EXPECT_LE(t.range.low, t.range.best_m);
  EXPECT_GE(t.range.high, t.range.best_m);
  // The configured m (1.5) is one of the points.
  EXPECT_DOUBLE_EQ(t.configured_m, 1.5);
  EXPECT_DOUBLE_EQ(t.configured_accuracy, accuracy_at(w, 1.5));
  // The drive has 40 queries off the map: hiding them beats answering every query.
  EXPECT_GT(t.range.best_accuracy, accuracy_at(w, 1e6));
  // A truth of another length is refused.
  GroundTruth short_truth = w.truth;
  short_truth.matches.pop_back();
  EXPECT_THROW(calibrate_with_truth(w.map, w.queries, m_only(), short_truth, o), Error);
}

TEST(CalibrateBlind, OffMapStretchIsHiddenWithoutTruth) {
  const World w = make_world(40, 21);
  const HeadCostSamples s = head_cost_samples(w.map, w.queries, m_only());
  ASSERT_EQ(s.on.size(), w.queries.rows());
  ASSERT_EQ(s.off.size(), w.queries.rows());
  const BlindChoice c = choose_m_without_truth(s.on, s.off, 40.0 / 200.0);
  // Backwards the search follows no route, so its head costs are higher.
  EXPECT_GT(c.separation, 0.6);
  // The blind m hides the off-map stretch better than never hiding.
  EXPECT_GT(accuracy_at(w, c.m), accuracy_at(w, 1e6));
  LocalizerConfig back;
  back.search.step_min = -1;
  EXPECT_THROW(head_cost_samples(w.map, w.queries, back), Error);
}

TEST(CalibrateCli, WithAndWithoutTruth) {
  test::TempDir dir;
  const std::string cfg = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";
  ASSERT_EQ(test::run_seqloc("synth --out d --seed 3 --traversals day,rain --frames 120 --detour rain@60:40", dir).code, 0);
  ASSERT_EQ(test::run_seqloc("build-map --config '" + cfg + "' --drive day=d/day --poses d/day/poses.csv --out map", dir).code, 0);
  const test::CommandRun t = test::run_seqloc(
      "calibrate --map map --query d/rain --config '" + cfg +
          "' --gt d/rain/poses.csv --gt-radius 10 --points 5 --refine 2 --json cal.json --write-config m.yaml",
      dir);
  ASSERT_EQ(t.code, 0) << t.out;
  EXPECT_NE(t.out.find("best accuracy"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("off-map head cost"), std::string::npos) << t.out;
  const auto js = nlohmann::json::parse(test::slurp(dir.file("cal.json")));
  EXPECT_EQ(js["chosen_by"], "ground truth");
  EXPECT_GT(js["without_truth"]["separation"].get<double>(), 0.0);
  EXPECT_GE(js["with_truth"]["curve"].size(), 5u);  // --points 5 (and the refinement)
  EXPECT_EQ(js["with_truth"]["m"], js["chosen_m"]);
  // The written config loads and carries the chosen m.
  const LocalizerConfig c = load_localizer_config(dir.file("m.yaml"));
  EXPECT_NEAR(c.search.non_match_cost, js["chosen_m"].get<double>(), 1e-4);

  const test::CommandRun blind = test::run_seqloc("calibrate --map map --query d/rain --off-map-share 0.3", dir);
  ASSERT_EQ(blind.code, 0) << blind.out;
  EXPECT_NE(blind.out.find("without ground truth"), std::string::npos);
  EXPECT_EQ(blind.out.find("with ground truth ("), std::string::npos);
  // Bad input: a clear message naming the option.
  const test::CommandRun nocfg = test::run_seqloc("calibrate --map map --query d/rain --write-config x.yaml", dir);
  EXPECT_NE(nocfg.code, 0);
  EXPECT_NE(nocfg.out.find("--write-config"), std::string::npos) << nocfg.out;
  const test::CommandRun bad = test::run_seqloc("calibrate --map map --query d/rain --search magic", dir);
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("--search"), std::string::npos) << bad.out;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.yaml")));
}

}  // namespace
}  // namespace seqloc
