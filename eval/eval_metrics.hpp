#pragma once
// The metrics of docs/evaluation.md, computed from per-query answers and a GroundTruth.
// Every function is a plain computation on small vectors: no I/O, throws seqloc::Error when
// the inputs do not fit together (answers for a different number of queries than the truth).
//
// Scores are costs: lower = better (a distance, a sequence distance, SeqSLAM's ratio, the
// node cost of the graph search).
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "eval/eval_truth.hpp"

namespace seqloc {

// One query's single best answer. present = false: the method gave no candidate at all
// (e.g. ABLE-M before L frames); such a query is never "answered" at any threshold.
struct Answer {
  bool present = false;
  FrameRef match;
  double score = std::numeric_limits<double>::infinity();
};

// ---- paper 001's accuracy (the 0.5 rule) ------------------------------------------------
// Per query: TP = answered and inside the truth set; TN = unanswered, empty set;
// FP = answered, empty set; FN = unanswered, non-empty set; answered but wrong where a
// match exists = 0.5 FP + 0.5 FN. acc = (TP + TN) / (TP + TN + FP + FN) = ... / queries.
struct AccuracyCounts {
  double tp = 0, tn = 0, fp = 0, fn = 0;
  double accuracy() const;
};
// Answered = present (the method's own decision, e.g. the graph's real/hidden state).
AccuracyCounts accuracy_counts(const GroundTruth& truth, const std::vector<Answer>& answers);
// Answered = present and score <= m (the non-match cost as a threshold).
AccuracyCounts accuracy_counts_at(const GroundTruth& truth, const std::vector<Answer>& answers,
                                  double m);

struct AccuracyPoint {
  double m = 0;
  AccuracyCounts counts;
};
struct AccuracyCurve {
  std::vector<AccuracyPoint> points;  // in the order of the m values given
  std::size_t best = 0;  // index of the highest accuracy (the first one when tied)
  double best_accuracy() const { return points.empty() ? 0 : points[best].counts.accuracy(); }
  double best_m() const { return points.empty() ? 0 : points[best].m; }
};
// Picks the best point of points made elsewhere (e.g. one graph-search run per m).
AccuracyCurve make_accuracy_curve(std::vector<AccuracyPoint> points);
// The range of m around the best point whose accuracy stays within `tolerance` of the best:
// the contiguous run of points (in ascending m) containing the best one (the first part of
// `seqloc calibrate` with ground truth).
struct MRange {
  double best_m = 0, best_accuracy = 0, low = 0, high = 0;
};
MRange good_m_range(const AccuracyCurve& curve, double tolerance);
// Threshold methods: accuracy_counts_at for each m.
AccuracyCurve accuracy_sweep(const GroundTruth& truth, const std::vector<Answer>& answers,
                             const std::vector<double>& ms);
// m values that visit every distinct outcome of a threshold sweep: one below the lowest
// present score (nothing answered), then every distinct present score, ascending. With
// `max_points` > 0 and more distinct scores, evenly spaced ones of them (the first and
// last kept).
std::vector<double> sweep_thresholds(const std::vector<Answer>& answers, std::size_t max_points = 0);

// ---- precision-recall (single best match per query) ------------------------------------
// Threshold t: answers present with score <= t are accepted (ties enter together).
// precision = correct accepted / accepted; recall = correct accepted / queries with truth
// (accepted answers to queries without truth count against precision only).
struct PRPoint {
  double threshold = 0, precision = 0, recall = 0;
};
struct PRCurve {
  std::vector<PRPoint> points;  // one per distinct score, ascending threshold
  // Trapezoids over (recall, precision) in threshold order, starting at recall 0 with the
  // first point's precision; 0 without points.
  double auc = 0;
  // The largest recall of a point whose precision is exactly 1 (0 when none).
  double recall_at_full_precision = 0;
};
PRCurve precision_recall(const GroundTruth& truth, const std::vector<Answer>& answers);

// "At least one" PR (paper 002): each query offers several scored matches. Threshold t
// accepts every match with score <= t. precision = correct accepted matches / accepted
// matches; recall = queries with at least one correct accepted match / queries with truth.
struct ScoredMatch {
  FrameRef ref;
  double score = 0;
};
PRCurve at_least_one_pr(const GroundTruth& truth,
                        const std::vector<std::vector<ScoredMatch>>& matches);

// ---- Recall@N --------------------------------------------------------------------------
// A query is recalled at N when a correct frame is among the first N of its ranked list.
// Drop: queries without truth are left out (VPR_Tutorial: denominator = queries with
// truth). Miss: they stay in and count as misses (VPR-methods-evaluation: denominator =
// all queries).
enum class NoTruthRule { Drop, Miss };
std::string to_string(NoTruthRule rule);
std::vector<double> recall_at_n(const GroundTruth& truth,
                                const std::vector<std::vector<FrameRef>>& ranked,
                                const std::vector<std::size_t>& ns, NoTruthRule rule);

// ---- time per query --------------------------------------------------------------------
// Percentiles by linear interpolation between order statistics (position p * (n - 1), as
// numpy's default), so the median of an even count is the mean of the middle two.
struct TimeStats {
  std::size_t count = 0;
  double mean = 0, median = 0, p95 = 0, p99 = 0;  // seconds
};
double percentile(std::vector<double> values, double p);
TimeStats time_stats(const std::vector<double>& seconds);

}  // namespace seqloc
