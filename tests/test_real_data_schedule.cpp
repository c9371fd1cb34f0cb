// relocalization_confidence on the real Nordland images (summer map, winter query): the
// candidate index asked only while the last answer's confidence is under 0.9, against the
// shipped fixed schedule (every 2 queries), with LDB codes and with the thumbnail floats.
// Prints the accuracies and the share of queries that asked the index; asserts the gated
// run asks less and stays within 0.005 of the schedule's online accuracy. Skips when
// ../shared is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "features/describer.hpp"
#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

struct ScheduleResult {
  double accuracy = 0, asked = 0;
};

ScheduleResult run(const DescriptorMatrix& summer, const DescriptorMatrix& winter, float gate) {
  DescriptorCosts costs({&summer});
  PlainLayout layout({static_cast<std::uint32_t>(summer.rows())});
  SearchConfig cfg;  // the constant-speed model (SearchConfig{})
  cfg.relocalization_confidence = gate;
  LazySearch search(layout, cfg);
  std::size_t correct = 0, asked = 0;
  for (std::size_t q = 0; q < winter.rows(); ++q) {
    costs.set_query(winter, q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates()) {
      cands = exhaustive_candidates(costs, layout, cfg.relocalization_candidates);
      ++asked;
    }
    const QueryAnswer a = search.step(costs, cands);
    correct += a.real &&
               std::llabs(static_cast<long long>(a.match.frame) - static_cast<long long>(q)) <= 1;
  }
  const double n = static_cast<double>(winter.rows());
  return {static_cast<double>(correct) / n, static_cast<double>(asked) / n};
}

TEST(RealData, NordlandRelocalizationWhenUnsureKeepsTheAccuracy) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  DescriptorConfig thumb;
  thumb.method = "thumbnail";
  for (const DescriptorConfig& dc : {DescriptorConfig{}, thumb}) {
    const Describer d{dc};
    const auto summer = describe_images(d, list_images(base + "/summer")).descriptors;
    const auto winter = describe_images(d, list_images(base + "/winter")).descriptors;
    const ScheduleResult fixed = run(summer, winter, 0.0f), gated = run(summer, winter, 0.9f);
    std::printf("Nordland %s: fixed schedule %.4f (asked %.3f), confidence < 0.9 %.4f (asked %.3f)\n",
                dc.method.c_str(), fixed.accuracy, fixed.asked, gated.accuracy, gated.asked);
    EXPECT_LT(gated.asked, fixed.asked) << dc.method;
    EXPECT_GE(gated.accuracy, fixed.accuracy - 0.005) << dc.method;
  }
}

}  // namespace
}  // namespace seqloc
