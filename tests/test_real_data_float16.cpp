// float16 storage on the real Nordland images (summer map, winter query) with the SeqSLAM
// thumbnail floats (2048-d): the constant-speed search with exact candidates on the float32 map and
// on its float16 copy (as `build-map --float16` stores it). Prints both online accuracies;
// asserts they are within 0.005 (issue 15's bar). The same for PQ codes of the summer map
// (`build-map --pq M`, the codebook learnt from the summer frames) at 128 and 64 bytes a
// frame (1/64 and 1/128 of float32). Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "features/describer.hpp"
#include "features/pq.hpp"
#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

struct StorageRun {
  double accuracy = 0;
  std::vector<FrameRef> answers;
};

StorageRun run(const DescriptorMatrix& summer, const DescriptorMatrix& winter) {
  DescriptorCosts costs({&summer});
  PlainLayout layout({static_cast<std::uint32_t>(summer.rows())});
  const SearchConfig cfg;  // the constant-speed model (SearchConfig{})
  LazySearch search(layout, cfg);
  StorageRun r;
  std::size_t correct = 0;
  for (std::size_t q = 0; q < winter.rows(); ++q) {
    costs.set_query(winter, q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates())
      cands = exhaustive_candidates(costs, layout, cfg.relocalization_candidates);
    const QueryAnswer a = search.step(costs, cands);
    r.answers.push_back(a.real ? a.match : FrameRef{~0u, ~0u});
    correct += a.real &&
               std::llabs(static_cast<long long>(a.match.frame) - static_cast<long long>(q)) <= 1;
  }
  r.accuracy = static_cast<double>(correct) / static_cast<double>(winter.rows());
  return r;
}

// float16 and PQ copies of the summer map against the float32 one: the thumbnails described
// once, each storage searched with the same config.
TEST(RealData, NordlandThumbnailFloat16AndPqMapsKeepTheAccuracy) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  DescriptorConfig thumb;
  thumb.method = "thumbnail";
  const Describer d{thumb};
  const auto summer = describe_images(d, list_images(base + "/summer")).descriptors;
  const auto winter = describe_images(d, list_images(base + "/winter")).descriptors;
  const DescriptorMatrix summer16 = summer.to_float16();
  ASSERT_TRUE(summer16.is_float16());
  const StorageRun f32 = run(summer, winter), f16 = run(summer16, winter);
  std::size_t same = 0;
  for (std::size_t q = 0; q < f32.answers.size(); ++q) same += f32.answers[q] == f16.answers[q];
  std::printf("Nordland thumbnail (%zu-d): float32 map %.4f, float16 map %.4f, %zu of %zu "
              "answers equal\n",
              summer.dims(), f32.accuracy, f16.accuracy, same, f32.answers.size());
  EXPECT_GE(f32.accuracy, 0.95);
  EXPECT_LE(std::fabs(f32.accuracy - f16.accuracy), 0.005);
  // PQ codes learnt from the summer frames, as build-map --pq M stores them.
  for (const std::size_t msub : {128u, 64u}) {
    PqTrainOptions o;
    o.subquantizers = msub;
    const DescriptorMatrix codes = pq_encode(summer, train_pq({&summer}, o));
    const StorageRun pq = run(codes, winter);
    std::printf("Nordland thumbnail (%zu-d): float32 map %.4f, PQ %zu bytes a frame %.4f\n",
                summer.dims(), f32.accuracy, msub, pq.accuracy);
    EXPECT_GE(pq.accuracy, f32.accuracy - 0.01) << msub;  // measured: -0.005 (128), -0.003 (64)
  }
}

}  // namespace
}  // namespace seqloc
