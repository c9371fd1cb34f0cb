#pragma once
// Every number of one evaluation run, per method, and its JSON / CSV / Markdown forms
// (docs/evaluation.md of the project says which definitions are used).
#include <cstddef>
#include <string>
#include <vector>

#include "eval/eval_baselines.hpp"
#include "eval/eval_metrics.hpp"
#include "eval/eval_robust.hpp"

namespace seqloc {

inline const std::vector<std::size_t> kRecallNs = {1, 5, 10, 20};

struct MethodReport {
  std::string name;
  std::size_t queries = 0;
  AccuracyCurve accuracy;          // swept over m (graph / exact: one run per m)
  bool decides = false;
  AccuracyCounts decided;          // graph / exact: at the configured m
  double configured_m = 0;
  PRCurve pr;
  PRCurve at_least_one;
  // Recall@N for kRecallNs; NaN where the method gives fewer candidates than N (graph and
  // exact give one answer: only N = 1 is reported).
  std::vector<double> recall_drop, recall_miss;
  std::size_t candidates = 0;      // longest ranked list
  TimeStats time;
  double evaluations_per_query = 0;
  double candidate_evaluations_per_query = 0;  // the relocalization scans' share (graph)
};

// Metrics of one run. `accuracy` is given for methods that must be re-run per m; empty =
// sweep the run's scores as thresholds (at most `sweep_points` values).
MethodReport make_report(const GroundTruth& truth, const MethodRun& run,
                         std::vector<AccuracyPoint> accuracy = {}, std::size_t sweep_points = 200,
                         double configured_m = 0);

// Lazy against exact: the share of queries with the same online answer (same state and,
// when real, the same frame), and the lazy search's share of the exact search's cost
// evaluations.
struct LazyVsExact {
  double agreement = 0;
  double accuracy_ratio = 0;       // best accuracy lazy / exact
  double evaluation_fraction = 0;  // lazy evaluations / exact evaluations
  double search_evaluation_fraction = 0;  // the same without the relocalization scans
};
LazyVsExact compare_lazy_exact(const MethodRun& lazy, const MethodRun& exact,
                               const MethodReport& lazy_report, const MethodReport& exact_report);

struct EvalContext {
  std::string map, query, truth_rule, descriptor, machine, config;
  std::size_t map_sequences = 0, map_frames = 0, queries = 0, queries_with_truth = 0;
  bool has_lazy_vs_exact = false;
  LazyVsExact lazy_vs_exact;
  // One row per (query stream, deciding method); in report.json as "robustness" and in
  // summary.md as its own section when not empty.
  std::vector<RobustnessRow> robustness;
};

std::string report_json(const EvalContext& ctx, const std::vector<MethodReport>& reports);
// Long format: method,metric,value (one row per number of the JSON but the curves).
std::string report_metrics_csv(const std::vector<MethodReport>& reports);
// method,kind,x,y,tp,tn,fp,fn: PR (x = recall, y = precision, threshold in x2) etc.
std::string report_curves_csv(const std::vector<MethodReport>& reports);
std::string report_markdown(const EvalContext& ctx, const std::vector<MethodReport>& reports,
                            const std::vector<std::string>& pictures);

}  // namespace seqloc
