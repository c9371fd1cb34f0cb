#include "eval/eval_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "io/error.hpp"

#include <nlohmann/json.hpp>

namespace seqloc {

MethodReport make_report(const GroundTruth& truth, const MethodRun& run,
                         std::vector<AccuracyPoint> accuracy, std::size_t sweep_points,
                         double configured_m) {
  MethodReport r;
  r.name = run.name;
  r.queries = run.best.size();
  r.decides = run.decides;
  r.configured_m = configured_m;
  if (run.decides) r.decided = accuracy_counts(truth, run.decided);
  r.accuracy = accuracy.empty()
                   ? accuracy_sweep(truth, run.best, sweep_thresholds(run.best, sweep_points))
                   : make_accuracy_curve(std::move(accuracy));
  r.pr = precision_recall(truth, scored_answers(run));
  r.at_least_one = at_least_one_pr(truth, run.ranked);
  std::vector<std::vector<FrameRef>> ranked(run.ranked.size());
  for (std::size_t q = 0; q < run.ranked.size(); ++q) {
    for (const auto& m : run.ranked[q]) ranked[q].push_back(m.ref);
    r.candidates = std::max(r.candidates, ranked[q].size());
  }
  r.recall_drop = recall_at_n(truth, ranked, kRecallNs, NoTruthRule::Drop);
  r.recall_miss = recall_at_n(truth, ranked, kRecallNs, NoTruthRule::Miss);
  for (std::size_t i = 0; i < kRecallNs.size(); ++i)
    if (kRecallNs[i] > std::max<std::size_t>(r.candidates, 1)) {
      r.recall_drop[i] = std::nan("");
      r.recall_miss[i] = std::nan("");
    }
  r.time = time_stats(run.seconds);
  r.evaluations_per_query =
      r.queries ? static_cast<double>(run.evaluations) / static_cast<double>(r.queries) : 0;
  r.candidate_evaluations_per_query =
      r.queries ? static_cast<double>(run.candidate_evaluations) / static_cast<double>(r.queries) : 0;
  return r;
}

LazyVsExact compare_lazy_exact(const MethodRun& lazy, const MethodRun& exact,
                               const MethodReport& lr, const MethodReport& er) {
  if (lazy.decided.size() != exact.decided.size())
    throw Error("lazy vs exact: runs over different numbers of queries");
  LazyVsExact c;
  std::size_t same = 0;
  for (std::size_t q = 0; q < lazy.decided.size(); ++q) {
    const Answer& a = lazy.decided[q];
    const Answer& b = exact.decided[q];
    same += a.present == b.present && (!a.present || a.match == b.match);
  }
  c.agreement = lazy.decided.empty() ? 0 : static_cast<double>(same) / static_cast<double>(lazy.decided.size());
  c.accuracy_ratio = er.accuracy.best_accuracy() > 0
                         ? lr.accuracy.best_accuracy() / er.accuracy.best_accuracy() : 0;
  c.evaluation_fraction =
      exact.evaluations ? static_cast<double>(lazy.evaluations) / static_cast<double>(exact.evaluations) : 0;
  c.search_evaluation_fraction =
      exact.evaluations ? static_cast<double>(lazy.evaluations - lazy.candidate_evaluations) /
                              static_cast<double>(exact.evaluations)
                        : 0;
  return c;
}

namespace {
// A CSV cell: 10 significant digits, "null" when not finite (as report.json writes it).
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
// NaN and infinities are null (nlohmann::json writes null for them too).
nlohmann::ordered_json counts_json(const AccuracyCounts& c) {
  return {{"accuracy", c.accuracy()}, {"tp", c.tp}, {"tn", c.tn}, {"fp", c.fp}, {"fn", c.fn}};
}
nlohmann::ordered_json pr_json(const PRCurve& c) {
  nlohmann::ordered_json points = nlohmann::ordered_json::array();
  for (const auto& p : c.points) points.push_back({p.threshold, p.precision, p.recall});
  return {{"auc", c.auc}, {"recall_at_100_precision", c.recall_at_full_precision}, {"points", points}};
}
std::string fmt(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}
}  // namespace

std::string report_json(const EvalContext& ctx, const std::vector<MethodReport>& reports) {
  nlohmann::ordered_json o;
  o["map"] = ctx.map;
  o["map_sequences"] = ctx.map_sequences;
  o["map_frames"] = ctx.map_frames;
  o["query"] = ctx.query;
  o["queries"] = ctx.queries;
  o["queries_with_truth"] = ctx.queries_with_truth;
  o["ground_truth"] = ctx.truth_rule;
  o["descriptor"] = ctx.descriptor;
  o["config"] = ctx.config;
  o["machine"] = ctx.machine;
  o["definitions"] = {
      {"accuracy", "paper 001, wrong answer = 0.5 FP + 0.5 FN"},
      {"pr",
       "single best match per query, threshold on score (lower = better); graph, exact and "
       "graph-fabmap score by confidence: 1 - confidence for a real answer, 1 + confidence for a "
       "hidden one"},
      {"auc", "trapezoids over (recall, precision) from recall 0"},
      {"recall_at_n_drop", "queries without ground truth dropped (VPR_Tutorial)"},
      {"recall_at_n_miss", "queries without ground truth counted as misses (VPR-methods-evaluation)"},
      {"at_least_one",
       "paper 002: recalled if one accepted match of the query is correct; precision over matches"},
      {"time", "seconds per query, percentiles by linear interpolation"}};
  if (ctx.has_lazy_vs_exact)
    o["lazy_vs_exact"] = {{"agreement", ctx.lazy_vs_exact.agreement},
                          {"accuracy_ratio", ctx.lazy_vs_exact.accuracy_ratio},
                          {"evaluation_fraction", ctx.lazy_vs_exact.evaluation_fraction},
                          {"search_evaluation_fraction", ctx.lazy_vs_exact.search_evaluation_fraction}};
  nlohmann::ordered_json methods = nlohmann::ordered_json::object();
  for (const MethodReport& r : reports) {
    nlohmann::ordered_json m;
    m["best_accuracy"] = r.accuracy.best_accuracy();
    m["best_m"] = r.accuracy.best_m();
    if (!r.accuracy.points.empty()) {
      const MRange g = good_m_range(r.accuracy, 0.01);
      m["best_counts"] = counts_json(r.accuracy.points[r.accuracy.best].counts);
      m["m_range_within_0.01"] = {g.low, g.high};
    }
    if (r.decides) {
      m["configured_m"] = r.configured_m;
      m["at_configured_m"] = counts_json(r.decided);
    }
    nlohmann::ordered_json curve = nlohmann::ordered_json::array();
    for (const auto& p : r.accuracy.points) curve.push_back({p.m, p.counts.accuracy()});
    m["accuracy_curve"] = curve;
    m["pr"] = pr_json(r.pr);
    m["at_least_one"] = pr_json(r.at_least_one);
    nlohmann::ordered_json at_n;
    for (std::size_t i = 0; i < kRecallNs.size(); ++i)
      at_n[std::to_string(kRecallNs[i])] = {{"drop", r.recall_drop[i]}, {"miss", r.recall_miss[i]}};
    m["recall_at_n"] = at_n;
    m["time_per_query_s"] = {{"count", r.time.count}, {"mean", r.time.mean}, {"median", r.time.median},
                             {"p95", r.time.p95},     {"p99", r.time.p99}};
    m["evaluations_per_query"] = r.evaluations_per_query;
    m["candidate_evaluations_per_query"] = r.candidate_evaluations_per_query;
    methods[r.name] = std::move(m);
  }
  o["methods"] = std::move(methods);
  if (!ctx.robustness.empty()) o["robustness"] = robustness_json(ctx.robustness);
  return o.dump(2) + "\n";
}

std::string report_metrics_csv(const std::vector<MethodReport>& reports) {
  std::ostringstream o;
  o << "method,metric,value\n";
  for (const MethodReport& r : reports) {
    auto row = [&](const std::string& m, double v) { o << r.name << "," << m << "," << num(v) << "\n"; };
    row("best_accuracy", r.accuracy.best_accuracy());
    row("best_m", r.accuracy.best_m());
    if (r.decides) {
      row("configured_m", r.configured_m);
      row("accuracy_at_configured_m", r.decided.accuracy());
    }
    row("pr_auc", r.pr.auc);
    row("recall_at_100_precision", r.pr.recall_at_full_precision);
    row("at_least_one_auc", r.at_least_one.auc);
    row("at_least_one_recall_at_100_precision", r.at_least_one.recall_at_full_precision);
    for (std::size_t i = 0; i < kRecallNs.size(); ++i) {
      row("recall_at_" + std::to_string(kRecallNs[i]) + "_drop", r.recall_drop[i]);
      row("recall_at_" + std::to_string(kRecallNs[i]) + "_miss", r.recall_miss[i]);
    }
    row("time_median_s", r.time.median);
    row("time_p95_s", r.time.p95);
    row("time_p99_s", r.time.p99);
    row("evaluations_per_query", r.evaluations_per_query);
    row("candidate_evaluations_per_query", r.candidate_evaluations_per_query);
  }
  return o.str();
}

std::string report_curves_csv(const std::vector<MethodReport>& reports) {
  std::ostringstream o;
  o << "method,curve,threshold,precision,recall,accuracy\n";
  for (const MethodReport& r : reports) {
    for (const auto& p : r.accuracy.points)
      o << r.name << ",accuracy," << num(p.m) << ",,," << num(p.counts.accuracy()) << "\n";
    for (const auto& p : r.pr.points)
      o << r.name << ",pr," << num(p.threshold) << "," << num(p.precision) << "," << num(p.recall) << ",\n";
    for (const auto& p : r.at_least_one.points)
      o << r.name << ",at_least_one," << num(p.threshold) << "," << num(p.precision) << ","
        << num(p.recall) << ",\n";
  }
  return o.str();
}

std::string report_markdown(const EvalContext& ctx, const std::vector<MethodReport>& reports,
                            const std::vector<std::string>& pictures) {
  std::ostringstream o;
  o << "# seqloc eval\n\n- map: `" << ctx.map << "` (" << ctx.map_sequences << " sequences, "
    << ctx.map_frames << " frames)\n- query: `" << ctx.query << "` (" << ctx.queries << " frames, "
    << ctx.queries_with_truth << " with a match)\n- ground truth: " << ctx.truth_rule
    << "\n- descriptor: " << ctx.descriptor << "\n- machine: " << ctx.machine << "\n\n"
    << "| method | best acc (0.5 rule) | at m | acc at config m | PR AUC | R@100%P | R@1 | R@5 | "
       "R@10 | R@20 | at-least-one AUC | ms/query median | p95 | p99 | evals/query (reloc) |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const MethodReport& r : reports)
    o << "| " << r.name << " | " << fmt(r.accuracy.best_accuracy()) << " | "
      << fmt(r.accuracy.best_m(), 2) << " | " << (r.decides ? fmt(r.decided.accuracy()) : "-")
      << " | " << fmt(r.pr.auc) << " | " << fmt(r.pr.recall_at_full_precision) << " | "
      << fmt(r.recall_drop[0]) << " | " << fmt(r.recall_drop[1]) << " | " << fmt(r.recall_drop[2])
      << " | " << fmt(r.recall_drop[3]) << " | " << fmt(r.at_least_one.auc) << " | "
      << fmt(r.time.median * 1e3) << " | " << fmt(r.time.p95 * 1e3) << " | "
      << fmt(r.time.p99 * 1e3) << " | " << fmt(r.evaluations_per_query, 0)
      << (r.candidate_evaluations_per_query > 0 ? " (" + fmt(r.candidate_evaluations_per_query, 0) + ")" : "")
      << " |\n";
  o << "\nRecall@N here drops queries without ground truth (VPR_Tutorial); metrics.csv also "
       "has the variant that counts them as misses. For graph and exact the ranked "
       "list is the search's best hypotheses after the query (the answer first), so R@N > 1 "
       "counts the alternatives the search holds. Accuracy follows paper 001 (a wrong answer where a "
       "match exists counts 0.5 FP + 0.5 FN), best over the swept non-match cost m; for fi, "
       "ablem and seqslam m is a threshold on their score, for graph and exact the search is "
       "re-run per m. evals/query of graph counts the search's cost evaluations plus the "
       "relocalization candidate scans, in brackets (with the `exact` candidate index a scan "
       "costs every map frame).\n";
  if (ctx.has_lazy_vs_exact)
    o << "\nLazy vs exact: the same online answer on " << fmt(100 * ctx.lazy_vs_exact.agreement, 1)
      << "% of queries; best accuracy " << fmt(100 * ctx.lazy_vs_exact.accuracy_ratio, 1)
      << "% of the exact search's, with " << fmt(100 * ctx.lazy_vs_exact.evaluation_fraction, 2)
      << "% of its cost evaluations (the search alone "
      << fmt(100 * ctx.lazy_vs_exact.search_evaluation_fraction, 2)
      << "%, the rest relocalization scans).\n";
  if (!ctx.robustness.empty()) o << "\n" << robustness_markdown(ctx.robustness);
  if (!pictures.empty()) {
    o << "\n";
    for (const auto& p : pictures) o << "![" << p << "](" << p << ")\n";
  }
  return o.str();
}

}  // namespace seqloc
