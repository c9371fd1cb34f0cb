// Derived robustness streams of `seqloc eval` (eval/eval_robust.hpp): the frames a speed
// or a detour picks, the truth carried along, the descriptors and matrix rows they copy,
// the errors of bad options, and the robustness metrics (queries to recover, off-map "no
// match", on-map right, PR by confidence) on hand-made answers.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

#include "eval/eval_report.hpp"
#include "eval/eval_robust.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

FrameRef f(std::uint32_t j) { return {0, j}; }

std::vector<std::size_t> indices(const DerivedStream& s) {
  std::vector<std::size_t> out;
  for (const auto& p : s.picks) {
    EXPECT_FALSE(p.detour);
    out.push_back(p.index);
  }
  return out;
}

TEST(EvalRobust, SpeedStreamsPickFloorOfKTimesS) {
  EXPECT_EQ(indices(speed_stream(4, 0.5)), (std::vector<std::size_t>{0, 0, 1, 1, 2, 2, 3, 3}));
  EXPECT_EQ(indices(speed_stream(7, 1.5)), (std::vector<std::size_t>{0, 1, 3, 4, 6}));
  EXPECT_EQ(indices(speed_stream(7, 2)), (std::vector<std::size_t>{0, 2, 4, 6}));
  EXPECT_EQ(indices(speed_stream(7, 3)), (std::vector<std::size_t>{0, 3, 6}));
  EXPECT_EQ(indices(speed_stream(5, 1)), (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  // 1.5 keeps 2 of every 3 frames, 0.5 doubles the length.
  EXPECT_EQ(speed_stream(1788, 1.5).size(), 1192u);
  EXPECT_EQ(speed_stream(1788, 0.5).size(), 3576u);
  EXPECT_EQ(speed_stream(1788, 3).size(), 596u);
  // A decimal speed gives the frames its decimal products name (0.29 * 100 = 29).
  EXPECT_EQ(speed_stream(100, 0.29).picks[100].index, 29u);
  EXPECT_EQ(speed_stream(1788, 2).name, "speed 2");
  EXPECT_EQ(speed_stream(10, 0.5).name, "speed 0.5");
}

TEST(EvalRobust, SpeedOptionsAndTheirErrors) {
  EXPECT_EQ(parse_speeds("0.5,1.5,2,3"), (std::vector<double>{0.5, 1.5, 2, 3}));
  EXPECT_EQ(parse_speeds(" 2 "), (std::vector<double>{2}));
  for (const char* bad : {"0", "-1", "2,0", "abc", "", "1,,2x", "nan", "inf", "5000", "0.001"}) {
    const std::string msg = test::error_message([&] { parse_speeds(bad); });
    EXPECT_NE(msg.find("--speeds"), std::string::npos) << bad << ": " << msg;
  }
  EXPECT_NE(test::error_message([] { speed_stream(10, 0); }).find("> 0"), std::string::npos);
  EXPECT_NE(test::error_message([] { speed_stream(10, -2); }).find("--speeds"), std::string::npos);
  EXPECT_NE(test::error_message([] { speed_stream(0, 1); }).find("no queries"), std::string::npos);
}

TEST(EvalRobust, TruthIsCarriedAlongForAnyKindOfTruth) {
  // Hand-made sets (as from a matching-set CSV or positions): query 2 has none.
  GroundTruth gt;
  gt.rule = "hand";
  gt.matches = {{f(0), f(1)}, {f(5)}, {}, {f(7), f(8), f(9)}, {f(2)}};
  const DerivedStream s15 = speed_stream(5, 1.5);  // frames 0, 1, 3, 4
  const GroundTruth t15 = derive_truth(gt, s15);
  ASSERT_EQ(t15.queries(), 4u);
  EXPECT_EQ(t15.matches[0], gt.matches[0]);
  EXPECT_EQ(t15.matches[1], gt.matches[1]);
  EXPECT_EQ(t15.matches[2], gt.matches[3]);
  EXPECT_EQ(t15.matches[3], gt.matches[4]);
  const GroundTruth t05 = derive_truth(gt, speed_stream(5, 0.5));
  ASSERT_EQ(t05.queries(), 10u);
  for (std::size_t k = 0; k < 10; ++k) EXPECT_EQ(t05.matches[k], gt.matches[k / 2]) << k;
  EXPECT_FALSE(t05.has_match(4));  // frame 2 twice, no truth
  EXPECT_FALSE(t05.has_match(5));
  const GroundTruth t2 = derive_truth(gt, speed_stream(5, 2));  // frames 0, 2, 4
  EXPECT_EQ(t2.matches, (std::vector<std::vector<FrameRef>>{gt.matches[0], {}, gt.matches[4]}));
  const GroundTruth t3 = derive_truth(gt, speed_stream(5, 3));  // frames 0, 3
  EXPECT_EQ(t3.matches, (std::vector<std::vector<FrameRef>>{gt.matches[0], gt.matches[3]}));
  EXPECT_NE(t3.rule.find("speed 3"), std::string::npos);
  // A stream longer than the truth is an error, not a silent miss.
  GroundTruth short_gt;
  short_gt.matches = {{f(0)}};
  EXPECT_NE(test::error_message([&] { derive_truth(short_gt, speed_stream(3, 1)); }).find("beyond"),
            std::string::npos);
}

TEST(EvalRobust, DetourReplacesAHalfOpenRangeWithOffMapFrames) {
  const DetourSpec d = parse_detour("2:5");
  EXPECT_EQ(d.first, 2u);
  EXPECT_EQ(d.end, 5u);
  const DerivedStream s = detour_stream(8, d, 4);
  ASSERT_EQ(s.size(), 8u);
  EXPECT_EQ(s.name, "detour 2:5");
  const std::vector<StreamPick> want = {{false, 0}, {false, 1}, {true, 0},  {true, 1},
                                        {true, 2},  {false, 5}, {false, 6}, {false, 7}};
  EXPECT_EQ(s.picks, want);
  const GroundTruth gt = derive_truth(truth_by_alignment(8, 0, 8, 1), s);
  for (std::size_t k = 0; k < 8; ++k) EXPECT_EQ(gt.has_match(k), k < 2 || k >= 5) << k;
  EXPECT_TRUE(gt.correct(5, f(5)));
  // Errors: B <= A, not A:B, B beyond the drive, too few detour frames.
  for (const char* bad : {"5:2", "3:3", "2", "a:4", "-1:3", "2:"}) {
    const std::string msg = test::error_message([&] { parse_detour(bad); });
    EXPECT_NE(msg.find("--detour"), std::string::npos) << bad << ": " << msg;
  }
  EXPECT_NE(test::error_message([] { parse_detour("5:2"); }).find("greater than A"),
            std::string::npos);
  EXPECT_NE(test::error_message([&] { detour_stream(4, d, 10); }).find("beyond the drive"),
            std::string::npos);
  const std::string few = test::error_message([&] { detour_stream(8, d, 2); });
  EXPECT_NE(few.find("--detour-images"), std::string::npos) << few;
  EXPECT_NE(few.find("needs 3"), std::string::npos) << few;
}

TEST(EvalRobust, DerivedDescriptorsAndMatrixRowsAreCopiedFromTheirSources) {
  const DescriptorMatrix drive = test::random_codes(6, 256, 1);
  const DescriptorMatrix other = test::random_codes(3, 256, 2);
  const DerivedStream s = detour_stream(6, parse_detour("1:3"), 3);
  const DescriptorMatrix q = derive_queries(drive, &other, s);
  ASSERT_EQ(q.rows(), 6u);
  auto same = [](const DescriptorMatrix& a, std::size_t i, const DescriptorMatrix& b,
                 std::size_t j) {
    for (std::size_t w = 0; w < a.words_per_row(); ++w)
      if (a.code(i)[w] != b.code(j)[w]) return false;
    return true;
  };
  EXPECT_TRUE(same(q, 0, drive, 0));
  EXPECT_TRUE(same(q, 1, other, 0));
  EXPECT_TRUE(same(q, 2, other, 1));
  EXPECT_TRUE(same(q, 3, drive, 3));
  EXPECT_TRUE(same(q, 5, drive, 5));
  const DescriptorMatrix h = derive_queries(drive, nullptr, speed_stream(6, 0.5));
  ASSERT_EQ(h.rows(), 12u);
  EXPECT_TRUE(same(h, 7, drive, 3));
  // Float descriptors, and a detour source of another size is refused.
  DescriptorMatrix fl = DescriptorMatrix::floats(4, 3);
  for (std::size_t r = 0; r < 4; ++r)
    for (std::size_t c = 0; c < 3; ++c) fl.mutable_vec(r)[c] = static_cast<float>(10 * r + c);
  const DescriptorMatrix fq = derive_queries(fl, nullptr, speed_stream(4, 3));
  ASSERT_EQ(fq.rows(), 2u);
  EXPECT_EQ(fq.vec(1)[2], 32.0f);
  const DescriptorMatrix small = test::random_codes(3, 128, 3);
  EXPECT_NE(test::error_message([&] { derive_queries(drive, &small, s); }).find("--detour-images"),
            std::string::npos);
  EXPECT_NE(test::error_message([&] { derive_queries(drive, nullptr, s); }).find("--detour-images"),
            std::string::npos);
  // Matrix rows.
  std::vector<float> v(4 * 3), w(2 * 3, 9.0f);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i);
  const MatrixCosts m(4, 3, v, MatrixCosts::Values::Cost);
  const MatrixCosts det(2, 3, w, MatrixCosts::Values::Cost);
  const MatrixCosts dm = derive_matrix(m, &det, detour_stream(4, parse_detour("2:4"), 2));
  ASSERT_EQ(dm.rows(), 4u);
  EXPECT_EQ(dm.row_values(1)[0], 3.0f);
  EXPECT_EQ(dm.row_values(2)[1], 9.0f);
  EXPECT_EQ(dm.row_values(3)[2], 9.0f);
  const MatrixCosts sm = derive_matrix(m, nullptr, speed_stream(4, 2));
  ASSERT_EQ(sm.rows(), 2u);
  EXPECT_EQ(sm.row_values(1)[2], 8.0f);
}

TEST(EvalRobust, AlignmentTruthOfAPartialMapLeavesLaterQueriesOffTheMap) {
  // A map of the drive's first 1200 frames, the whole 1788-frame drive as query.
  const GroundTruth gt = truth_by_alignment(1788, 0, 1200, 1);
  EXPECT_EQ(gt.queries_with_match(), 1200u);
  EXPECT_TRUE(gt.correct(1199, f(1198)));
  EXPECT_FALSE(gt.has_match(1200));
  EXPECT_FALSE(gt.has_match(1787));
  EXPECT_NE(gt.rule.find("off the map"), std::string::npos);
}

Answer real(std::uint32_t j) { return {true, f(j), 0.0}; }

TEST(EvalRobust, QueriesToRecoverOnHandMadeAnswers) {
  // Truth: on 0-2, off 3-4, on 5-9, off 10, on 11-13, off 14, on 15-16.
  GroundTruth gt;
  gt.matches.resize(17);
  for (std::size_t k : {0, 1, 2, 5, 6, 7, 8, 9, 11, 12, 13, 15, 16})
    gt.matches[k] = {f(static_cast<std::uint32_t>(k))};
  std::vector<Answer> a(17);  // "no match" unless set
  a[0] = real(0);
  a[5] = real(99);   // wrong
  a[6] = real(0);    // wrong
  a[8] = real(8);    // right: 3 queries after the return at 5
  a[11] = real(11);  // right at once: 0
  a[15] = real(3);   // wrong, then nothing right: unrecovered (stretch of 2)
  const Recovery r = recovery_counts(gt, a);
  EXPECT_EQ(r.returns, 3u);
  EXPECT_EQ(r.counts, (std::vector<std::size_t>{3, 0, 2}));
  EXPECT_EQ(r.unrecovered, 1u);
  EXPECT_EQ(r.max, 3u);
  EXPECT_DOUBLE_EQ(r.mean, 5.0 / 3.0);
  // A drive that starts on the map and never leaves it has no return.
  GroundTruth on = truth_by_alignment(5, 0, 5, 1);
  const Recovery none = recovery_counts(on, std::vector<Answer>(5));
  EXPECT_EQ(none.returns, 0u);
  EXPECT_TRUE(std::isnan(none.mean));
  EXPECT_NE(
      test::error_message([&] { recovery_counts(on, std::vector<Answer>(4)); }).find("answers"),
      std::string::npos);
}

TEST(EvalRobust, SeveralDetoursAreSeveralStreams) {
  const auto ds = parse_detours("1:3,5:7");
  ASSERT_EQ(ds.size(), 2u);
  EXPECT_EQ(ds[0].first, 1u);
  EXPECT_EQ(ds[1].end, 7u);
  for (const std::string bad : {"1:3,", "1:3,,5:7", ",1:3", ""}) {
    const std::string msg = test::error_message([&] { parse_detours(bad); });
    EXPECT_NE(msg.find("--detour"), std::string::npos) << "'" << bad << "': " << msg;
  }
}

// A deterministic matrix of raw costs: normal noise (Box-Muller on a linear congruential
// generator), for planted low cells.
std::vector<float> noise_rows(std::size_t queries, std::size_t frames, unsigned seed) {
  std::vector<float> m(queries * frames);
  unsigned x = seed;
  auto uniform = [&] {
    x = x * 1664525u + 1013904223u;
    return (static_cast<double>((x >> 8) & 0xffff) + 0.5) / 65536.0;
  };
  for (float& v : m)
    v = static_cast<float>(std::sqrt(-2.0 * std::log(uniform())) *
                           std::cos(6.283185307 * uniform()));
  return m;
}

// The plain version the incremental table is checked against: every window's sums written
// out, z-scored row by row.
struct Direct {
  std::uint32_t best;
  float gap;
};
Direct direct_window(const std::vector<float>& m, std::size_t frames, std::size_t q, std::size_t k,
                     std::size_t distinct) {
  auto z = [&](std::size_t row, std::size_t r) {
    double mean = 0, ss = 0;
    for (std::size_t j = 0; j < frames; ++j) mean += m[row * frames + j];
    mean /= static_cast<double>(frames);
    for (std::size_t j = 0; j < frames; ++j)
      ss += (m[row * frames + j] - mean) * (m[row * frames + j] - mean);
    return (m[row * frames + r] - mean) / std::sqrt(ss / static_cast<double>(frames));
  };
  std::vector<double> sums(frames, INFINITY);
  for (std::size_t r = k - 1; r < frames; ++r) {
    double s = 0;
    for (std::size_t i = 0; i < k; ++i) s += z(q - i, r - i);
    sums[r] = s;
  }
  std::size_t at = 0;
  for (std::size_t r = 0; r < frames; ++r)
    if (sums[r] < sums[at]) at = r;
  double second = INFINITY;
  for (std::size_t r = 0; r < frames; ++r)
    if ((r > at ? r - at : at - r) > distinct) second = std::min(second, sums[r]);
  return {static_cast<std::uint32_t>(at),
          std::isinf(second) ? INFINITY : static_cast<float>(second - sums[at])};
}

SequenceDetectorTable table_of(const std::vector<float>& m, std::size_t queries, std::size_t frames,
                               std::size_t windows, std::size_t distinct) {
  return sequence_detector_table(
      queries, frames,
      [&](std::size_t q, float* out) {
        std::copy(m.begin() + static_cast<std::ptrdiff_t>(q * frames),
                  m.begin() + static_cast<std::ptrdiff_t>((q + 1) * frames), out);
      },
      windows, distinct);
}

TEST(SequenceDetector, TheTableEqualsTheSumsWrittenOut) {
  const std::size_t queries = 14, frames = 40, windows = 5, distinct = 3;
  const std::vector<float> m = noise_rows(queries, frames, 7);
  const SequenceDetectorTable t = table_of(m, queries, frames, windows, distinct);
  for (std::size_t q = 0; q < queries; ++q)
    for (std::size_t k = 1; k <= windows; ++k) {
      const float gap = t.gap[q * windows + k - 1];
      if (k > q + 1) {
        EXPECT_TRUE(std::isnan(gap)) << q << " " << k;  // the window does not fit
        continue;
      }
      const Direct d = direct_window(m, frames, q, k, distinct);
      EXPECT_EQ(t.best[q * windows + k - 1], d.best) << q << " " << k;
      EXPECT_NEAR(gap, d.gap, 1e-4) << q << " " << k;
    }
  // A row that is not finite is named.
  std::vector<float> bad = m;
  bad[3 * frames + 5] = NAN;
  const std::string msg =
      test::error_message([&] { table_of(bad, queries, frames, windows, distinct); });
  EXPECT_NE(msg.find("query 3"), std::string::npos) << msg;
}

TEST(SequenceDetector, TheReferenceIsTheBestWindowAtTheLowestThresholdWithinTheBudget) {
  // On 0-19 (frames 10..29), off 20-39, back on 40-59 (frames 60..79) with weak cells: a
  // single query hardly tells the place, a window of several does.
  const std::size_t queries = 60, frames = 120, windows = 8, distinct = 5;
  std::vector<float> m = noise_rows(queries, frames, 3);
  GroundTruth gt;
  gt.matches.resize(queries);
  for (std::size_t q = 0; q < queries; ++q) {
    if (q >= 20 && q < 40) continue;
    const std::size_t fr = q < 20 ? 10 + q : 20 + q;
    m[q * frames + fr] -= q < 20 ? 3.0f : 1.5f;
    gt.matches[q] = {f(static_cast<std::uint32_t>(fr))};
  }
  const SequenceDetectorTable t = table_of(m, queries, frames, windows, distinct);
  // The same choice by brute force: every window, every threshold (each off-map gap and -inf).
  auto brute = [&](double budget) {
    double best = INFINITY;
    std::size_t best_k = 0;
    for (std::size_t k = 1; k <= windows; ++k) {
      std::vector<float> cuts{-INFINITY};
      for (std::size_t q = 20; q < 40; ++q) cuts.push_back(t.gap[q * windows + k - 1]);
      double here = INFINITY;
      for (float cut : cuts) {
        auto fires = [&](std::size_t q) {
          const float v = t.gap[q * windows + k - 1];
          return !std::isnan(v) && v > cut;
        };
        std::size_t alarms = 0;
        for (std::size_t q = 20; q < 40; ++q) alarms += fires(q);
        if (static_cast<double>(alarms) > budget * 20 + 1e-9) continue;
        std::size_t j = 40;
        while (j < queries && !(fires(j) && gt.correct(j, f(t.best[j * windows + k - 1])))) ++j;
        here = std::min(here, static_cast<double>(j - 40));
      }
      if (here < best) best = here, best_k = k;
    }
    return std::make_pair(best, best_k);
  };
  for (double budget : {0.0, 0.05, 0.2, 1.0}) {
    const DetectorReference r = detector_reference(t, gt, budget);
    const auto [mean, k] = brute(budget);
    EXPECT_DOUBLE_EQ(r.recover_mean, mean) << budget;
    EXPECT_EQ(r.window, k) << budget;
    EXPECT_LE(r.false_alarms, budget + 1e-9) << budget;
  }
  // A larger budget allows more detectors: never a later return. Without false alarms the
  // weak return is still told within its stretch.
  double last = INFINITY;
  for (double budget : {0.0, 0.05, 0.1, 0.2, 0.5, 1.0}) {
    const double here = detector_reference(t, gt, budget).recover_mean;
    EXPECT_LE(here, last) << budget;
    last = here;
  }
  EXPECT_LT(detector_reference(t, gt, 0.0).recover_mean, 20.0);
  // No return, no reference; a table of another length is refused.
  GroundTruth on = truth_by_alignment(queries, 0, frames, 1);
  EXPECT_TRUE(std::isnan(detector_reference(t, on, 0.1).recover_mean));
  GroundTruth shorter = gt;
  shorter.matches.pop_back();
  EXPECT_NE(test::error_message([&] { detector_reference(t, shorter, 0.1); }).find("queries"),
            std::string::npos);
}

TEST(EvalRobust, RobustnessRowAndConfidenceScores) {
  // 6 queries: 0-1 on, 2-3 off, 4-5 on.
  GroundTruth gt;
  gt.matches = {{f(0)}, {f(1)}, {}, {}, {f(4)}, {f(5)}};
  MethodRun run;
  run.name = "graph";
  run.decides = true;
  run.best = {real(0), real(7), real(2), real(3), real(4), real(5)};
  run.decided = {real(0), Answer{}, Answer{}, real(3), Answer{}, real(5)};
  run.confidence = {0.9f, 0.2f, 0.8f, 0.3f, 0.6f, 0.7f};
  run.ranked.resize(6);
  run.seconds.assign(6, 0.0);
  const std::vector<Answer> s = scored_answers(run);
  ASSERT_EQ(s.size(), 6u);
  EXPECT_NEAR(s[0].score, 0.1, 1e-6);  // real: 1 - c
  EXPECT_NEAR(s[1].score, 1.2, 1e-6);  // hidden: 1 + c
  EXPECT_NEAR(s[3].score, 0.7, 1e-6);
  EXPECT_EQ(s[1].match, f(7));  // the head stays the answer
  const RobustnessRow r = robustness_row("detour 2:4", gt, run, 1.5);
  EXPECT_EQ(r.queries, 6u);
  EXPECT_EQ(r.off_map, 2u);
  EXPECT_EQ(r.on_map, 4u);
  EXPECT_DOUBLE_EQ(r.off_map_no_match, 0.5);  // 2 hidden, 3 answered
  EXPECT_DOUBLE_EQ(r.on_map_right, 0.5);      // 0 and 5 right
  // TP 2, TN 1, FP 1 (query 3), FN 2 (queries 1, 4): 3 / 6.
  EXPECT_DOUBLE_EQ(r.accuracy, 0.5);
  EXPECT_EQ(r.recovery.returns, 1u);
  EXPECT_EQ(r.recovery.counts, (std::vector<std::size_t>{1}));
  // PR by confidence: query 0 (0.1, right), 5 (0.3, right), 3 (0.7, off map: wrong) ...
  const PRCurve pr = precision_recall(gt, s);
  EXPECT_DOUBLE_EQ(pr.recall_at_full_precision, 0.5);
  EXPECT_DOUBLE_EQ(r.recall_at_full_precision, 0.5);
  EXPECT_DOUBLE_EQ(r.pr_auc, pr.auc);
  // The eval report's PR of a search is the same confidence-ranked one.
  const MethodReport rep = make_report(gt, run, {{1.5, accuracy_counts(gt, run.decided)}}, 0, 1.5);
  EXPECT_DOUBLE_EQ(rep.pr.auc, pr.auc);
  EXPECT_DOUBLE_EQ(rep.pr.recall_at_full_precision, 0.5);
  // The CSV, JSON and Markdown forms carry the row.
  const std::string csv = robustness_csv({r});
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "stream,method,queries,off_map,on_map,accuracy,off_map_no_match,on_map_right,returns,"
            "unrecovered,recover_mean,recover_max,pr_auc,recall_at_100_precision,detour_no_match,"
            "reference_recover,reference_window");
  EXPECT_NE(csv.find("\ndetour 2:4,graph,6,2,4,0.5,0.5,0.5,1,0,1,1,"), std::string::npos) << csv;
  EXPECT_EQ(csv.back(), '\n');
  EXPECT_EQ(csv.substr(csv.size() - 4), ",,,\n")
      << "no stream given: the detour's share is empty (and no reference was measured)";
  EXPECT_TRUE(std::isnan(r.detour_no_match));
  // With the stream: the share among the queries the detour put in (2 and 3; query 2 is
  // hidden), not among every off-map query.
  DerivedStream stream;
  stream.name = "detour 2:4";
  stream.picks = {{false, 0}, {false, 1}, {true, 0}, {true, 1}, {false, 4}, {false, 5}};
  const RobustnessRow d = robustness_row("detour 2:4", gt, run, 1.5, &stream);
  EXPECT_DOUBLE_EQ(d.detour_no_match, 0.5);
  EXPECT_NE(robustness_csv({d}).find(",0.5,,\n"), std::string::npos);
  stream.picks[3].detour = false;  // only query 2 is the detour's: hidden
  EXPECT_DOUBLE_EQ(robustness_row("detour 2:4", gt, run, 1.5, &stream).detour_no_match, 1.0);
  stream.picks.pop_back();
  EXPECT_NE(test::error_message([&] { robustness_row("detour 2:4", gt, run, 1.5, &stream); })
                .find("5 queries"),
            std::string::npos);
  const nlohmann::ordered_json js = robustness_json({r});
  ASSERT_EQ(js.size(), 1u);
  EXPECT_EQ(js[0]["off_map_no_match"].get<double>(), 0.5);
  EXPECT_NE(robustness_markdown({r}).find("| detour 2:4 | graph | 6 | 2 |"), std::string::npos);
  // Without confidences (fi, ablem, ...) the scores are the method's own.
  MethodRun fi = run;
  fi.confidence.clear();
  EXPECT_DOUBLE_EQ(scored_answers(fi)[1].score, 0.0);
  // A method that makes no decision has no robustness row.
  fi.decides = false;
  EXPECT_NE(test::error_message([&] { robustness_row("plain", gt, fi, 1); }).find("no match"),
            std::string::npos);
}

}  // namespace
}  // namespace seqloc
