// Ground truth and metrics of the evaluation on tiny hand-made cases; every expected value
// is worked out in the comment beside it.
#include <gtest/gtest.h>

#include <fstream>

#include "eval/eval_metrics.hpp"
#include "eval/eval_truth.hpp"
#include "io/error.hpp"
#include "maps/positions.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

FrameRef f(std::uint32_t j, std::uint32_t s = 0) { return {s, j}; }
Answer ans(std::uint32_t j, double score) { return {true, f(j), score}; }
GroundTruth truth(std::vector<std::vector<FrameRef>> m) {
  GroundTruth gt;
  gt.matches = std::move(m);
  return gt;
}

TEST(EvalTruth, AlignmentWithToleranceClipsAtTheEnds) {
  const GroundTruth gt = truth_by_alignment(5, 0, 4, 1);
  ASSERT_EQ(gt.queries(), 5u);
  EXPECT_EQ(gt.matches[0], (std::vector<FrameRef>{f(0), f(1)}));
  EXPECT_EQ(gt.matches[2], (std::vector<FrameRef>{f(1), f(2), f(3)}));
  EXPECT_EQ(gt.matches[3], (std::vector<FrameRef>{f(2), f(3)}));  // 2..4 clipped to 2..3
  // Query 4's own frame is beyond the 4-frame sequence: off the map, although frame 3
  // lies within the tolerance.
  EXPECT_TRUE(gt.matches[4].empty());
  EXPECT_TRUE(gt.correct(2, f(3)));
  EXPECT_FALSE(gt.correct(2, f(0)));
  EXPECT_FALSE(gt.correct(9, f(0)));  // beyond the truth
  EXPECT_EQ(truth_by_alignment(3, 0, 1, 0).queries_with_match(), 1u);
}

TEST(EvalTruth, CorridorCsvAndItsErrors) {
  test::TempDir dir;
  const std::string p = dir.file("gt.csv");
  std::ofstream(p) << "query_index,matching_ref_indices\n0,0 1 2\n1,\n3,4 3\n";
  const GroundTruth gt = truth_from_csv(p, 0, 5);
  ASSERT_EQ(gt.queries(), 4u);  // largest index 3 + 1
  EXPECT_EQ(gt.matches[0].size(), 3u);
  EXPECT_TRUE(gt.matches[1].empty());  // empty cell: no match
  EXPECT_TRUE(gt.matches[2].empty());  // not listed: no match
  EXPECT_EQ(gt.matches[3], (std::vector<FrameRef>{f(3), f(4)}));  // sorted
  EXPECT_EQ(truth_from_csv(p, 0, 5, 6).queries(), 6u);
  try {
    truth_from_csv(p, 0, 4);  // reference 4 beyond 4 frames
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gt.csv:4"), std::string::npos) << e.what();
  }
  // Read by the libraries' one CSV reader: Windows line ends, a comment line and spaces
  // around fields give the same sets; line numbers in messages count every line.
  std::ofstream(p) << "query_index,matching_ref_indices\r\n# from a tool\r\n0, 0 1 2\r\n1,\r\n3,4 3\r\n";
  const GroundTruth crlf = truth_from_csv(p, 0, 5);
  EXPECT_EQ(crlf.matches, gt.matches);
  std::ofstream(p) << "query_index,matching_ref_indices\n# c\n0,0\n0,1\n";
  try {
    truth_from_csv(p, 0, 5);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gt.csv:4: query_index 0 listed twice"), std::string::npos)
        << e.what();
  }
  std::ofstream(p) << "query,refs\n";
  EXPECT_THROW(truth_from_csv(p, 0, 5), Error);
  std::ofstream(p) << "query_index,matching_ref_indices\n0,1 x\n";
  EXPECT_THROW(truth_from_csv(p, 0, 5), Error);
}

TEST(EvalTruth, RealCorridorFileParses) {
  const std::string p = test::shared_dir() + "/data/corridor/ground_truth.csv";
  if (!std::ifstream(p)) GTEST_SKIP() << "no " << p;
  const GroundTruth gt = truth_from_csv(p, 0, 1000000);
  EXPECT_GT(gt.queries_with_match(), 0u);
}

Map two_sequence_map() {
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Binary;
  spec.dims = 64;
  spec.method = "external";
  Map map(spec, PositionFrame{PositionKind::Metric, 0, 0});
  for (int t = 0; t < 2; ++t) {
    SequenceParts p;
    p.name = t ? "b" : "a";
    p.descriptors = DescriptorMatrix::binary(3, 64);
    for (int j = 0; j < 3; ++j) p.positions.push_back(Position{10.0 * j + t, 0.0});
    map.add_sequence(Sequence(std::move(p)));
  }
  map.add_correspondences({{f(1, 0), f(2, 1)}});
  return map;
}

// Frames at x = 0, 10, 20 (sequence a) and 1, 11, 21 (b). A query at x = 9 within 2 m:
// a:1 (1 m) and b:1 (2 m); a query at x = 100 has none; an unknown position has none.
TEST(EvalTruth, PositionsWithinRadiusAndPlaces) {
  const Map map = two_sequence_map();
  const GroundTruth gt =
      truth_by_positions({Position{9, 0}, Position{100, 0}, Position{}}, map, 2.0);
  EXPECT_EQ(gt.matches[0], (std::vector<FrameRef>{f(1, 0), f(1, 1)}));
  EXPECT_TRUE(gt.matches[1].empty());
  EXPECT_TRUE(gt.matches[2].empty());
  EXPECT_THROW(truth_by_positions({}, map, 0), Error);
  // Places: a:1 and b:2 are one place, so a truth of {a:1} widens to {a:1, b:2}.
  const GroundTruth wide = widen_by_places(truth({{f(1, 0)}, {f(0, 1)}}), map);
  EXPECT_EQ(wide.matches[0], (std::vector<FrameRef>{f(1, 0), f(2, 1)}));
  EXPECT_EQ(wide.matches[1], (std::vector<FrameRef>{f(0, 1)}));
  EXPECT_THROW(widen_by_places(truth({{f(5, 0)}}), map), Error);
  // A pose CSV in row order.
  test::TempDir dir;
  std::ofstream(dir.file("q.csv")) << "frame,x,y\n0,9,0\n1,100,0\n";
  const auto pos = read_query_positions(dir.file("q.csv"), map, 3);
  EXPECT_DOUBLE_EQ(pos[0].x, 9);
  EXPECT_FALSE(pos[2].known());
  // Positions from @utm image names (the map's x/y are metres in the same frame).
  TruthSpec names;
  names.source = "names";
  names.radius = 2.0;
  const GroundTruth by_name = load_ground_truth(
      names, map, 2, {"/q/@9.0@0.0@10@S@0@0@.jpg", "/q/@100@0@10@S@0@0@.jpg"});
  EXPECT_EQ(by_name.matches[0], gt.matches[0]);
  EXPECT_TRUE(by_name.matches[1].empty());
  EXPECT_THROW(load_ground_truth(names, map, 2, {"/q/a.jpg", "/q/b.jpg"}), Error);
  EXPECT_THROW(load_ground_truth(names, map, 2), Error);  // descriptors: no names
}

// `seqloc localize --truth-poses` judges a stream of unknown length by StreamPositionTruth:
// for every query and every answer it must say what the dense truth of `seqloc eval` says
// (rows out of order, gaps, an unknown position).
TEST(EvalTruth, StreamTruthIsTheDenseTruth) {
  const Map map = two_sequence_map();
  test::TempDir dir;
  std::ofstream(dir.file("q.csv")) << "frame,x,y\n3,21,0\n1,100,0\n0,0.5,0\n5,,\n6,11,0\n";
  const std::size_t queries = 8;
  const GroundTruth dense =
      truth_by_positions(read_query_positions(dir.file("q.csv"), map, queries), map, 2.0);
  const StreamPositionTruth stream(dir.file("q.csv"), map, 2.0);
  std::size_t with_match = 0;
  for (std::size_t q = 0; q < queries; ++q) {
    with_match += dense.has_match(q);
    EXPECT_EQ(stream.correct(q, false, {}), !dense.has_match(q)) << q;
    for (std::uint32_t t = 0; t < 2; ++t)
      for (std::uint32_t j = 0; j < 3; ++j)
        EXPECT_EQ(stream.correct(q, true, f(j, t)), dense.correct(q, f(j, t))) << q << " " << t << j;
  }
  EXPECT_EQ(with_match, 3u);  // q0 (x = 0.5: a:0, b:0), q3 (a:2, b:2), q6 (b:1, a:1)
  EXPECT_TRUE(stream.correct(0, true, f(0)));
  EXPECT_FALSE(stream.correct(0, true, f(1)));
  EXPECT_TRUE(stream.correct(1, false, {}));  // x = 100: no map frame that near
  EXPECT_THROW(StreamPositionTruth(dir.file("q.csv"), map, 0.0), Error);
}

// Lat/lon poses against a map whose positions are lat/lon: both are projected about the
// map's origin before metres are compared (localize once compared degrees with metres).
TEST(EvalTruth, StreamTruthProjectsLatLonAsTheMap) {
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Binary;
  spec.dims = 64;
  spec.method = "external";
  const PositionFrame frame{PositionKind::LatLon, 59.9, 10.75};
  Map map(spec, frame);
  const LocalProjection proj(frame.origin_lat, frame.origin_lon);
  SequenceParts p;
  p.name = "a";
  p.descriptors = DescriptorMatrix::binary(3, 64);
  for (int j = 0; j < 3; ++j) p.positions.push_back(proj.to_local(59.9 + 0.001 * j, 10.75));
  map.add_sequence(Sequence(std::move(p)));
  test::TempDir dir;
  // 0.001 degrees of latitude is about 111 m: query 0 is at frame 1, query 1 near frame 2.
  std::ofstream(dir.file("q.csv")) << "frame,lat,lon\n0,59.901,10.75\n1,59.90205,10.75\n";
  const StreamPositionTruth stream(dir.file("q.csv"), map, 10.0);
  EXPECT_TRUE(stream.correct(0, true, f(1)));
  EXPECT_FALSE(stream.correct(0, true, f(0)));
  EXPECT_TRUE(stream.correct(1, true, f(2)));
  EXPECT_FALSE(stream.correct(1, false, {}));
  std::ofstream(dir.file("xy.csv")) << "frame,x,y\n0,1,1\n";
  EXPECT_THROW(StreamPositionTruth(dir.file("xy.csv"), map, 10.0), Error);  // metres vs lat/lon
}

// Paper 001's rule: q0 right (TP 1), q1 wrong where truth exists (0.5 FP + 0.5 FN), q2 an
// answer without truth (FP 1), q3 silent with truth (FN 1), q4 silent without (TN 1).
// acc = (1 + 1) / 5 = 0.4.
TEST(EvalMetrics, AccuracyHalfRule) {
  const GroundTruth gt = truth({{f(0)}, {f(1)}, {}, {f(3)}, {}});
  const std::vector<Answer> a = {ans(0, 1), ans(7, 1), ans(2, 1), {}, {}};
  const AccuracyCounts c = accuracy_counts(gt, a);
  EXPECT_DOUBLE_EQ(c.tp, 1);
  EXPECT_DOUBLE_EQ(c.fp, 1.5);
  EXPECT_DOUBLE_EQ(c.fn, 1.5);
  EXPECT_DOUBLE_EQ(c.tn, 1);
  EXPECT_DOUBLE_EQ(c.accuracy(), 0.4);
  EXPECT_THROW(accuracy_counts(gt, {ans(0, 1)}), Error);
}

// Scores: q0 right at 1, q1 wrong at 2, q2 (no truth) at 3, q3 right at 4.
//  m = 0.5: nothing answered: FN 3, TN 1 -> 1/4.
//  m = 1: TP 1, FN 2, TN 1 -> 2/4.   m = 2: TP 1, FP .5, FN 1.5, TN 1 -> 2/4.
//  m = 3: q2 now FP: TP 1, TN 0 -> 1/4.  m = 4: TP 2 -> 2/4.
// Best 0.5, first reached at m = 1 (ties keep the first).
TEST(EvalMetrics, AccuracySweepOverNonMatchCost) {
  const GroundTruth gt = truth({{f(0)}, {f(1)}, {}, {f(3)}});
  const std::vector<Answer> a = {ans(0, 1), ans(5, 2), ans(2, 3), ans(3, 4)};
  const std::vector<double> ms = sweep_thresholds(a);
  ASSERT_EQ(ms.size(), 5u);
  EXPECT_LT(ms[0], 1.0);
  const AccuracyCurve c = accuracy_sweep(gt, a, ms);
  const std::vector<double> want = {0.25, 0.5, 0.5, 0.25, 0.5};
  for (std::size_t i = 0; i < want.size(); ++i)
    EXPECT_DOUBLE_EQ(c.points[i].counts.accuracy(), want[i]) << i;
  EXPECT_DOUBLE_EQ(c.best_accuracy(), 0.5);
  EXPECT_DOUBLE_EQ(c.best_m(), 1.0);
  // The sweep agrees with one count per m, in any order of m.
  const AccuracyCurve back = accuracy_sweep(gt, a, {4, 0.5, 2});
  EXPECT_DOUBLE_EQ(back.points[0].counts.accuracy(), accuracy_counts_at(gt, a, 4).accuracy());
  EXPECT_DOUBLE_EQ(back.points[2].counts.fp, 0.5);
  EXPECT_DOUBLE_EQ(back.points[2].counts.fn, 1.5);  // q1 half + q3 whole
}

// m: 0, 1, 2, 3, 4 with accuracy .2, .6, .58, .3, .59. Best .6 at m = 1; within 0.05:
// 1 and 2 (3 breaks the run, so 4 stays out although it is within).
TEST(EvalMetrics, GoodRangeOfM) {
  std::vector<AccuracyPoint> pts;
  const double acc[] = {0.2, 0.6, 0.58, 0.3, 0.59};
  for (int i = 4; i >= 0; --i) {  // any order
    AccuracyCounts c;
    c.tp = acc[i] * 100;
    c.fn = 100 - c.tp;
    pts.push_back({static_cast<double>(i), c});
  }
  const MRange r = good_m_range(make_accuracy_curve(pts), 0.05);
  EXPECT_DOUBLE_EQ(r.best_m, 1);
  EXPECT_NEAR(r.best_accuracy, 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(r.low, 1);
  EXPECT_DOUBLE_EQ(r.high, 2);
}

// Same answers: thresholds 1, 2, 3, 4 accept 1..4 answers, correct 1, 1, 1, 2; three
// queries have truth. P = 1, 1/2, 1/3, 1/2; R = 1/3, 1/3, 1/3, 2/3.
// AUC: from (0, 1) to (1/3, 1): 1/3; flat recall adds 0; (1/3, 1/3) -> (2/3, 1/2):
// 1/3 * (1/3 + 1/2) / 2 = 5/36; total 12/36 + 5/36 = 17/36. Recall at P = 1: 1/3.
TEST(EvalMetrics, PrecisionRecallAucAndRecallAtFullPrecision) {
  const GroundTruth gt = truth({{f(0)}, {f(1)}, {}, {f(3)}});
  const std::vector<Answer> a = {ans(0, 1), ans(5, 2), ans(2, 3), ans(3, 4)};
  const PRCurve c = precision_recall(gt, a);
  ASSERT_EQ(c.points.size(), 4u);
  EXPECT_DOUBLE_EQ(c.points[1].precision, 0.5);
  EXPECT_DOUBLE_EQ(c.points[3].recall, 2.0 / 3);
  EXPECT_NEAR(c.auc, 17.0 / 36, 1e-12);
  EXPECT_DOUBLE_EQ(c.recall_at_full_precision, 1.0 / 3);
}

// Ties: q0 (right) and q1 (wrong) share score 1, so they are accepted together: one point
// P = 1/2, R = 1/2, and no point has precision 1. Absent answers are never accepted.
TEST(EvalMetrics, PrecisionRecallTiesEnterTogether) {
  const GroundTruth gt = truth({{f(0)}, {f(1)}, {f(2)}});
  const std::vector<Answer> a = {ans(0, 1), ans(9, 1), {}};
  const PRCurve c = precision_recall(gt, a);
  ASSERT_EQ(c.points.size(), 1u);
  EXPECT_DOUBLE_EQ(c.points[0].precision, 0.5);
  EXPECT_DOUBLE_EQ(c.points[0].recall, 1.0 / 3);
  EXPECT_DOUBLE_EQ(c.recall_at_full_precision, 0);
  EXPECT_NEAR(c.auc, 1.0 / 3 * 0.5, 1e-12);  // (0, .5) -> (1/3, .5)
}

// Ranked lists; q2 has no truth. Drop: 3 queries count. R@1: q0 -> 1/3; R@2: q0, q1 ->
// 2/3; R@5: q3's right frame is 3rd -> 3/3. Miss: 4 queries count: 1/4, 2/4, 3/4.
TEST(EvalMetrics, RecallAtNDropOrMiss) {
  const GroundTruth gt = truth({{f(0)}, {f(1)}, {}, {f(3)}});
  const std::vector<std::vector<FrameRef>> r = {
      {f(0), f(5)}, {f(4), f(1)}, {f(2)}, {f(8), f(9), f(3)}};
  const auto drop = recall_at_n(gt, r, {1, 2, 5}, NoTruthRule::Drop);
  EXPECT_DOUBLE_EQ(drop[0], 1.0 / 3);
  EXPECT_DOUBLE_EQ(drop[1], 2.0 / 3);
  EXPECT_DOUBLE_EQ(drop[2], 1.0);
  const auto miss = recall_at_n(gt, r, {1, 2, 5}, NoTruthRule::Miss);
  EXPECT_DOUBLE_EQ(miss[0], 0.25);
  EXPECT_DOUBLE_EQ(miss[1], 0.5);
  EXPECT_DOUBLE_EQ(miss[2], 0.75);
}

// At least one: q0 offers (0 right @1, 7 wrong @2), q1 (1 right @3, 6 wrong @0.5), q2 has
// no truth and offers (2 @2). Thresholds 0.5, 1, 2, 3:
//  0.5: accepted {q1:6} 0 correct -> P 0, R 0
//  1:   + q0:0 right -> P 1/2, R 1/2
//  2:   + q0:7, q2:2 (tie at 2) -> 4 accepted, 1 right -> P 1/4, R 1/2
//  3:   + q1:1 right -> 5 accepted, 2 right -> P 2/5, R 2/2 = 1
TEST(EvalMetrics, AtLeastOneRecall) {
  const GroundTruth gt = truth({{f(0)}, {f(1)}, {}});
  const std::vector<std::vector<ScoredMatch>> m = {
      {{f(0), 1}, {f(7), 2}}, {{f(1), 3}, {f(6), 0.5}}, {{f(2), 2}}};
  const PRCurve c = at_least_one_pr(gt, m);
  ASSERT_EQ(c.points.size(), 4u);
  EXPECT_DOUBLE_EQ(c.points[0].precision, 0);
  EXPECT_DOUBLE_EQ(c.points[1].precision, 0.5);
  EXPECT_DOUBLE_EQ(c.points[1].recall, 0.5);
  EXPECT_DOUBLE_EQ(c.points[2].precision, 0.25);
  EXPECT_DOUBLE_EQ(c.points[3].precision, 0.4);
  EXPECT_DOUBLE_EQ(c.points[3].recall, 1.0);
  EXPECT_DOUBLE_EQ(c.recall_at_full_precision, 0);
}

// {1, 2, 3, 4}: median at position 1.5 -> 2.5; p95 at 2.85 -> 3.85; p99 at 2.97 -> 3.97.
TEST(EvalMetrics, TimePercentiles) {
  const TimeStats t = time_stats({4, 1, 3, 2});
  EXPECT_EQ(t.count, 4u);
  EXPECT_DOUBLE_EQ(t.mean, 2.5);
  EXPECT_DOUBLE_EQ(t.median, 2.5);
  EXPECT_NEAR(t.p95, 3.85, 1e-12);
  EXPECT_NEAR(t.p99, 3.97, 1e-12);
  EXPECT_EQ(time_stats({}).count, 0u);
}

}  // namespace
}  // namespace seqloc
