// FAB-MAP on the real Corridor images in ../shared/data (issue 7): a model trained on the
// reference drive finds the query drive's places far better than chance, and the result
// does not change from run to run. Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "eval/eval_fabmap.hpp"
#include "eval/eval_metrics.hpp"
#include "eval/eval_truth.hpp"
#include "fabmap/model.hpp"
#include "features/describer.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

TEST(FabMapRealData, CorridorBeatsChance) {
  const std::string base = test::shared_dir() + "/data/corridor";
  if (!std::filesystem::exists(base + "/ref"))
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  test::TempDir dir;
  // The shipped config, at upscale 1 and 500 words to keep the test short.
  std::ifstream in(std::string(SEQLOC_SOURCE_DIR) + "/configs/fabmap.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  text.replace(text.find("upscale: 2.0"), 12, "upscale: 1.0");
  text.replace(text.find("words: 1000"), 11, "words: 500");
  std::ofstream(dir.file("c.yaml")) << text;
  const fabmap::FabMapConfig cfg = fabmap::load_fabmap_config(dir.file("c.yaml"));

  const auto ref = list_images(base + "/ref"), query = list_images(base + "/query");
  const fabmap::FabMapModel model = fabmap::train_fabmap_model(ref, cfg);
  const auto map_words = fabmap::describe_image_files(model, ref);
  const auto query_words = fabmap::describe_image_files(model, query);
  Map map(Describer(DescriptorConfig{}).spec());
  {
    SequenceParts p;
    p.name = "ref";
    p.descriptors = test::random_codes(ref.size(), 256, 1);  // fabmap uses the words only
    map.add_sequence(Sequence(std::move(p)));
  }
  const GroundTruth gt = truth_from_csv(base + "/ground_truth.csv", 0,
                                        static_cast<std::uint32_t>(ref.size()), query.size());
  const MethodRun run = run_fabmap_words(map, map_words, query_words, model, cfg);
  std::vector<std::vector<FrameRef>> ranked;
  for (const auto& r : run.ranked) {
    ranked.emplace_back();
    for (const auto& m : r) ranked.back().push_back(m.ref);
  }
  const double r1 = recall_at_n(gt, ranked, {1}, NoTruthRule::Drop)[0];
  // Chance: a random place is correct with probability |truth| / 111, about 0.045.
  double chance = 0;
  for (const auto& m : gt.matches)
    chance += static_cast<double>(m.size()) / static_cast<double>(ref.size());
  chance /= static_cast<double>(gt.matches.size());
  std::printf("fabmap on Corridor: R@1 %.3f, chance %.3f\n", r1, chance);
  EXPECT_GT(r1, 4 * chance);
  // Deterministic: the same words and answers again.
  EXPECT_EQ(fabmap::describe_image_files(model, query), query_words);
  const fabmap::FabMapModel again = fabmap::train_fabmap_model(ref, cfg);
  EXPECT_EQ(again.tree.parent, model.tree.parent);
}

}  // namespace
}  // namespace seqloc
