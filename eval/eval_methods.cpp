#include "eval/eval_methods.hpp"

#include <algorithm>

#include "eval/calibrate.hpp"
#include "io/error.hpp"

namespace seqloc {

const std::vector<std::string>& descriptor_methods() {
  static const std::vector<std::string> names = {"graph", "exact", "fi", "ablem", "seqslam"};
  return names;
}

bool is_descriptor_method(const std::string& method) {
  const auto& n = descriptor_methods();
  return std::find(n.begin(), n.end(), method) != n.end();
}

MethodResult run_descriptor_method(const std::string& m, const Map& map,
                                   const DescriptorMatrix& queries, const LocalizerConfig& cfg,
                                   const GroundTruth& gt, const MethodOptions& o) {
  MethodResult r;
  std::vector<AccuracyPoint> acc;
  if (m == "graph" || m == "exact") {
    r.run = m == "graph" ? run_graph(map, queries, cfg) : run_exact(map, queries, cfg);
    // Accuracy over m: one run per m (calibrate.hpp's grid over the default run's head
    // costs); without the sweep, the run at the configured m alone.
    if (!o.sweep)
      acc = {{cfg.search.non_match_cost, accuracy_counts(gt, r.run.decided)}};
    else
      acc = search_accuracy_over_m(map, queries, cfg, gt,
                                   m_grid(r.run.best, o.sweep_points, cfg.search.non_match_cost),
                                   m == "graph" ? SweptSearch::Graph : SweptSearch::Exact, {},
                                   &r.run)
                .points;
  } else if (m == "fi") {
    r.run = run_fi(map, queries, cfg.float_metric);
  } else if (m == "ablem") {
    r.run = run_ablem(map, queries, o.ablem_length);
  } else if (m == "seqslam") {
    SeqSlamConfig s;
    s.ds = o.seqslam_ds;
    s.centred = !o.seqslam_online;
    r.run = run_seqslam(map, queries, s, cfg.float_metric);
  } else {
    throw make_error("methods", "unknown method '" + m + "' (graph, exact, fi, ablem, seqslam)");
  }
  r.report = make_report(gt, r.run, std::move(acc), 200, cfg.search.non_match_cost);
  return r;
}

}  // namespace seqloc
