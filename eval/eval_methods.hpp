#pragma once
// The registry of the harness's methods: every method `seqloc eval` (and the Python
// package's seqloc.evaluate) can run, by name, with what it needs and how it runs. Callers
// list, check and run methods through it only (no chains of ifs on names elsewhere), so the
// CLI, Python and the tests give the same numbers and the same list.
//
//   graph, exact           the searches (lazy graph search / exact DP), on descriptors or a
//                          cost matrix; they decide match / no match and are re-run per m;
//   fi, ablem, seqslam     the baselines on descriptors (eval_baselines.hpp);
//   fabmap, fabmap-group, fabmap-colour, fabmap-colour-group
//                          FAB-MAP 2.0 on the images' words (eval_fabmap.hpp);
//   graph-fabmap           the graph search on FAB-MAP's -log p as its costs.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "engine/localizer_config.hpp"
#include "eval/calibrate.hpp"
#include "eval/eval_baselines.hpp"
#include "eval/eval_report.hpp"
#include "eval/eval_truth.hpp"
#include "fabmap/bags.hpp"
#include "fabmap/config.hpp"
#include "fabmap/model.hpp"
#include "graph/cost_sources.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct MethodOptions {
  bool sweep = true;             // searches: accuracy over m, one run per m
  std::size_t sweep_points = 15;
  std::size_t ablem_length = 300;
  int seqslam_ds = 10;
  bool seqslam_online = false;
  fabmap::Grouping fabmap_group{5, 2};  // fabmap-group, fabmap-colour-group (N:T)
};

// FAB-MAP's inputs for one model: the model, its config, and the word counts of the map's
// frames (map order) and of the queries' images.
struct FabMapWords {
  fabmap::FabMapConfig config;
  fabmap::FabMapModel model;
  std::vector<fabmap::WordCounts> map_words, query_words;
};
enum class FabMapStack { Grey, Colour };  // the plain model, the colour-constant one

// What a method may need beyond the map and the query descriptors (bits of EvalMethod::needs).
enum MethodNeed : unsigned {
  kNeedsDescriptors = 1u,      // the query drive's descriptors (every method on a map)
  kNeedsImages = 2u,           // the query drive as images (their words)
  kNeedsFabMapModel = 4u,      // a FAB-MAP model and config (grey)
  kNeedsColourFabMapModel = 8u // a FAB-MAP model and config of the colour-constant stack
};

// One evaluation on a map: the inputs every method gets.
struct MethodInputs {
  const Map* map = nullptr;
  const DescriptorMatrix* queries = nullptr;
  const LocalizerConfig* config = nullptr;
  const GroundTruth* truth = nullptr;
  MethodOptions options;
  // FAB-MAP methods: the words under the model of a stack (the caller loads and computes
  // them once, on first use). Empty: no FAB-MAP model available (an error naming the method).
  std::function<const FabMapWords&(FabMapStack)> fabmap;
};

struct MethodResult {
  MethodRun run;
  MethodReport report;
};

struct EvalMethod {
  std::string name;
  std::string description;  // one line, for --list-methods and the help
  unsigned needs = kNeedsDescriptors;
  // The searches (graph, exact): their decisions are re-run per m by calibration, and on
  // streams derived from the drive (robustness); empty for the others.
  std::optional<SweptSearch> search;
  // Runs the method on a map and gives its run and its report (accuracy over m for the
  // methods re-run per m, swept thresholds else).
  std::function<MethodResult(const MethodInputs&)> run;
  // The method on a precomputed cost matrix alone (`seqloc eval --matrix`); empty when it
  // cannot run on one.
  std::function<MethodRun(const MatrixCosts&, const LocalizerConfig&)> run_matrix;

  bool has_need(MethodNeed n) const { return (needs & n) != 0; }
};

// Every registered method, in the order reports list them.
const std::vector<EvalMethod>& eval_methods();
// The method called `name`; else a seqloc::Error from `where` listing the registered ones.
const EvalMethod& eval_method(const std::string& name, const std::string& where = "methods");
// "graph, exact, fi, ..." (of the methods passing `keep`, all when empty).
std::string eval_method_names(const std::function<bool(const EvalMethod&)>& keep = {});
// The methods run when none are asked for: those needing the descriptors alone.
std::vector<std::string> default_eval_methods();
// One line per method: name, what it needs, description (`seqloc eval --list-methods`).
std::string eval_methods_table();

// Runs `method` on the map; throws seqloc::Error naming the method when an input it needs
// is missing (a FAB-MAP model).
MethodResult run_eval_method(const EvalMethod& method, const MethodInputs& inputs);
// By name (eval_method's error for an unknown one).
MethodResult run_eval_method(const std::string& method, const MethodInputs& inputs);
// Runs `method` on a cost matrix (its run_matrix; a seqloc::Error when it has none) with the
// accuracy over m as on a map.
MethodResult run_eval_method_on_matrix(const EvalMethod& method, const MatrixCosts& costs,
                                       const LocalizerConfig& config, const GroundTruth& truth,
                                       const MethodOptions& options);
// A search (method.search set) run once at `config` on the given queries, for derived
// streams; a seqloc::Error for the other methods.
MethodRun run_search_once(const EvalMethod& method, const Map& map,
                          const DescriptorMatrix& queries, const LocalizerConfig& config);

}  // namespace seqloc
