#pragma once
// The harness's methods on descriptors (graph, exact, fi, ablem, seqslam) by name: one
// place that runs a method and measures it, for `seqloc eval` and the Python package
// (seqloc.evaluate), so both give the same numbers.
#include <cstddef>
#include <string>
#include <vector>

#include "eval/eval_baselines.hpp"
#include "eval/eval_report.hpp"
#include "eval/eval_truth.hpp"
#include "engine/localizer_config.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct MethodOptions {
  bool sweep = true;             // graph / exact: accuracy over m, one run per m
  std::size_t sweep_points = 15;
  std::size_t ablem_length = 300;
  int seqslam_ds = 10;
  bool seqslam_online = false;
};

// "graph", "exact", "fi", "ablem", "seqslam".
const std::vector<std::string>& descriptor_methods();
bool is_descriptor_method(const std::string& method);

// Runs `method` (one of descriptor_methods(), else a seqloc::Error listing them) and gives its
// run and report (the report's accuracy: over m for the searches, swept thresholds else).
struct MethodResult {
  MethodRun run;
  MethodReport report;
};
MethodResult run_descriptor_method(const std::string& method, const Map& map,
                                   const DescriptorMatrix& queries, const LocalizerConfig& config,
                                   const GroundTruth& truth, const MethodOptions& options = {});

}  // namespace seqloc
