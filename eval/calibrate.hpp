#pragma once
// Choosing the non-match cost m (`seqloc calibrate`, issue 6), two ways:
//
// With ground truth: the graph search is re-run once per m (its path, not just its
// threshold, depends on m) and the m of the highest paper-001 accuracy is chosen, with the
// range of m whose accuracy stays within a tolerance of the best. A coarse grid from the
// spread of the head costs is refined once around its best point.
//
// Without ground truth: under the 0.5 rule an answer to a query that has a match scores
// at least 0.5 and a "no match" 0, so hiding only pays on queries the map does not cover.
// m is therefore chosen to maximise the expected accuracy
//     J(m) = (1 - pi) * F_on(m) + pi * (1 - F_off(m))
// where F_on is the distribution of the head's node cost when the drive follows the map
// (the query stream as it is, every node kept real), F_off the same cost when no route of
// the map is being followed (the query stream played backwards: the search's steps go
// forward only, so it cannot follow the map backwards), and pi the expected share of
// queries off the map (a user's prior; 0.1 by default). The head costs are what the search
// compares with m, so both distributions are in m's own units.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "engine/localizer_config.hpp"
#include "eval/eval_baselines.hpp"
#include "eval/eval_metrics.hpp"
#include "eval/eval_truth.hpp"
#include "io/descriptor_matrix.hpp"
#include "maps/map.hpp"

namespace seqloc {

// Which search is swept: the lazy graph search (Localizer) or the exact DP oracle.
enum class SweptSearch { Graph, Exact };

// Accuracy of a search's own real / hidden decisions for each m, in the order given: `run`
// runs it with a config (config's m replaced). `done` (may be null) is a run already made
// with `config` itself; its decisions are reused for m = the configured m instead of a second
// identical run. `on_run` (may be empty) is called after each m with its index, for progress.
AccuracyCurve accuracy_over_m(const GroundTruth& truth, const LocalizerConfig& config,
                              const std::vector<double>& ms,
                              const std::function<MethodRun(const LocalizerConfig&)>& run,
                              const MethodRun* done = nullptr,
                              const std::function<void(std::size_t)>& on_run = {});
// accuracy_over_m of the graph or the exact search on the map's descriptors.
AccuracyCurve search_accuracy_over_m(const Map& map, const DescriptorMatrix& queries,
                                     const LocalizerConfig& config, const GroundTruth& truth,
                                     const std::vector<double>& ms, SweptSearch search,
                                     const std::function<void(std::size_t)>& on_run = {},
                                     const MethodRun* done = nullptr);

// The coarse grid: `points` values spread over the head costs `scores` (sweep_thresholds),
// then a quarter and a half of their span beyond the largest (a larger m keeps more nodes
// real, so the best m may lie above every cost seen at the default m), and `configured_m`.
std::vector<double> m_grid(const std::vector<Answer>& scores, std::size_t points,
                           double configured_m);

struct TruthCalibration {
  AccuracyCurve curve;  // every m run (coarse grid, then the refinement), ascending m
  MRange range;         // best m and the range within `tolerance`
  double configured_m = 0;
  double configured_accuracy = 0;
  double tolerance = 0;
  std::size_t runs = 0;  // searches run (one per point: the configured m's is the first)
};
struct TruthCalibrationOptions {
  std::size_t points = 15;         // coarse grid
  std::size_t refine_points = 8;   // between the best point's neighbours (0 = no refinement)
  double tolerance = 0.01;
  SweptSearch search = SweptSearch::Graph;
};
TruthCalibration calibrate_with_truth(const Map& map, const DescriptorMatrix& queries,
                                      const LocalizerConfig& config, const GroundTruth& truth,
                                      const TruthCalibrationOptions& options,
                                      const std::function<void(std::size_t, std::size_t)>& progress = {});

// ---- without ground truth ----------------------------------------------------------------
struct BlindPoint {
  double m = 0;
  double answered_on = 0;  // F_on(m): share of on-map head costs <= m
  double hidden_off = 0;   // 1 - F_off(m): share of off-map head costs > m
  double objective = 0;    // J(m)
};
struct BlindChoice {
  double m = 0;               // the chosen m
  double off_map_share = 0;   // pi
  // P(an on-map cost < an off-map cost), ties counting half (the Mann-Whitney AUC): 1 =
  // the costs separate the two cleanly, 0.5 = m cannot tell them apart at all.
  double separation = 0;
  BlindPoint at;              // J and its parts at the chosen m
  std::vector<BlindPoint> curve;  // J at every distinct cost, ascending
};
// J(m) is a step function changing only at the observed costs; the chosen m is the middle
// of the widest-possible safe interval: the midpoint between the first maximising cost and
// the next distinct cost (the plateau's middle when J stays maximal over several). Both
// samples must be non-empty and finite; pi in [0, 1]. Throws seqloc::Error otherwise.
BlindChoice choose_m_without_truth(const std::vector<double>& on, const std::vector<double>& off,
                                   double off_map_share);

// The two samples of head node costs: the query stream forwards and backwards, each run
// with every node real (m far above any node cost).
struct HeadCostSamples {
  std::vector<double> on, off;
};
HeadCostSamples head_cost_samples(const Map& map, const DescriptorMatrix& queries,
                                  const LocalizerConfig& config);

}  // namespace seqloc
