// The graph search on the real Nordland images in ../shared/data (summer map, winter
// query, LDB 256, the constant-speed search, SearchConfig{}): at least 0.95 of the winter frames answered
// correctly online (real, within one frame), more than the best single image and ABLE-M's
// 80-frame sequences give on the same descriptors. Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "features/describer.hpp"
#include "features/sequence_distance.hpp"
#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

TEST(RealData, NordlandWinterOnSummerMapOnline) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  const Describer d{DescriptorConfig{}};
  const auto summer = describe_images(d, list_images(base + "/summer")).descriptors;
  const auto winter = describe_images(d, list_images(base + "/winter")).descriptors;
  DescriptorCosts costs({&summer});
  PlainLayout layout({static_cast<std::uint32_t>(summer.rows())});
  const SearchConfig cfg;  // the constant-speed model (SearchConfig{})
  LazySearch search(layout, cfg);
  std::size_t correct = 0, single = 0, evaluations = 0;
  for (std::size_t q = 0; q < winter.rows(); ++q) {
    costs.set_query(winter, q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates())
      cands = exhaustive_candidates(costs, layout, cfg.relocalization_candidates);
    const QueryAnswer a = search.step(costs, cands);
    correct += a.real &&
               std::llabs(static_cast<long long>(a.match.frame) - static_cast<long long>(q)) <= 1;
    evaluations += a.evaluations;
    const FrameRef best = exhaustive_candidates(costs, layout, 1)[0];
    single += std::llabs(static_cast<long long>(best.frame) - static_cast<long long>(q)) <= 1;
  }
  const double acc = static_cast<double>(correct) / static_cast<double>(winter.rows());
  const double acc_single = static_cast<double>(single) / static_cast<double>(winter.rows());
  // ABLE-M with 80-frame sequences on the same codes: best summer sequence per winter
  // sequence; the first 79 queries have no full sequence and count as not answered.
  const HammingMatrix seq = sequence_distance_matrix(winter, summer, 80);
  std::size_t ablem = 0;
  for (Eigen::Index q = 79; q < seq.rows(); ++q) {
    Eigen::Index best = 0;
    seq.row(q).minCoeff(&best);
    ablem += std::llabs(static_cast<long long>(best) - static_cast<long long>(q)) <= 1;
  }
  const double acc_ablem = static_cast<double>(ablem) / static_cast<double>(winter.rows());
  std::printf("ABLE-M, 80-frame sequences: %.4f\n", acc_ablem);
  EXPECT_GT(acc, acc_ablem);
  std::printf(
      "Nordland online accuracy %.4f (single best image %.4f), %.1f cost evaluations a query\n",
      acc, acc_single, static_cast<double>(evaluations) / static_cast<double>(winter.rows()));
  EXPECT_GE(acc, 0.95);
  EXPECT_GT(acc, acc_single);
  // Lazy: a small share of the exhaustive search's 1788 costs a query.
  EXPECT_LT(static_cast<double>(evaluations) / static_cast<double>(winter.rows()), 300.0);
}

}  // namespace
}  // namespace seqloc
