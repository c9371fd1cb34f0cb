// The evaluation harness on the real Nordland images in ../shared/data (summer map, winter
// query, LDB 256, the default config (the speed model), ground truth +-1 frame): the graph search beats
// exhaustive single-image search (FI) in best accuracy and in PR AUC, and ABLE-M too; the
// lazy search comes within 2 % of the exact search's accuracy. Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "eval/eval_baselines.hpp"
#include "eval/eval_report.hpp"
#include "features/describer.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

TEST(EvalRealData, NordlandGraphBeatsExhaustiveSearch) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer"))
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  const LocalizerConfig cfg;  // the defaults (LDB 256 even256, the speed model)
  const Describer d(cfg.descriptor);
  Map map(d.spec());
  {
    SequenceParts p;
    p.name = "summer";
    p.descriptors = describe_images(d, list_images(base + "/summer")).descriptors;
    map.add_sequence(Sequence(std::move(p)));
  }
  const DescriptorMatrix winter = describe_images(d, list_images(base + "/winter")).descriptors;
  const GroundTruth gt = truth_by_alignment(
      winter.rows(), 0, static_cast<std::uint32_t>(map.sequence(0).size()), 1);
  const MethodRun graph = run_graph(map, winter, cfg);
  const MethodRun exact = run_exact(map, winter, cfg);
  const MethodRun fi = run_fi(map, winter, cfg.float_metric);
  const MethodRun ablem = run_ablem(map, winter, 300);
  const double m = cfg.search.non_match_cost;
  const MethodReport g = make_report(gt, graph, {{m, accuracy_counts(gt, graph.decided)}}, 0, m);
  const MethodReport e = make_report(gt, exact, {{m, accuracy_counts(gt, exact.decided)}}, 0, m);
  const MethodReport f = make_report(gt, fi);
  const MethodReport a = make_report(gt, ablem);
  std::printf("accuracy at m = %.2f: graph %.4f, exact %.4f; best: fi %.4f, ablem %.4f\n", m,
              g.decided.accuracy(), e.decided.accuracy(), f.accuracy.best_accuracy(),
              a.accuracy.best_accuracy());
  std::printf("PR AUC: graph %.4f, exact %.4f, fi %.4f, ablem %.4f\n", g.pr.auc, e.pr.auc, f.pr.auc,
              a.pr.auc);
  EXPECT_GT(g.decided.accuracy(), f.accuracy.best_accuracy());
  EXPECT_GT(g.pr.auc, f.pr.auc);
  EXPECT_GT(g.decided.accuracy(), a.accuracy.best_accuracy());
  EXPECT_GE(g.decided.accuracy(), 0.98 * e.decided.accuracy());
  EXPECT_GE(g.decided.accuracy(), 0.95);

  // A low non-match cost hides most nodes; the lazy search must still find the route
  // through its relocalization candidates (before candidate paths were kept past the node
  // cap it gave 0.0 here, the exact search 0.82).
  LocalizerConfig low = cfg;
  low.search.non_match_cost = -0.21f;
  const double low_lazy = accuracy_counts(gt, run_graph(map, winter, low).decided).accuracy();
  const double low_exact = accuracy_counts(gt, run_exact(map, winter, low).decided).accuracy();
  std::printf("accuracy at m = -0.21: graph %.4f, exact %.4f\n", low_lazy, low_exact);
  EXPECT_GE(low_lazy, 0.85 * low_exact);
}

}  // namespace
}  // namespace seqloc
