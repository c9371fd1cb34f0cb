// LDB on real images from ../shared/data (Nordland summer/winter): the descriptor must
// carry place information across seasons the way the field measured it (single best
// image within one frame: 0.07-0.12 on this subset). Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <filesystem>

#include "features/describer.hpp"
#include "features/distance.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

const std::string kNordland = test::shared_dir() + "/data/nordland_summer_winter";

TEST(RealData, NordlandLdbSingleImageMatchingIsWhatTheFieldMeasured) {
  if (!std::filesystem::exists(kNordland + "/summer")) {
    GTEST_SKIP() << "no " << kNordland << " (../shared absent): real-data test skipped";
  }
  const Describer d{DescriptorConfig{}};
  const auto summer = describe_images(d, list_images(kNordland + "/summer")).descriptors;
  const auto winter = describe_images(d, list_images(kNordland + "/winter")).descriptors;
  ASSERT_EQ(summer.rows(), 1788u);
  ASSERT_EQ(winter.rows(), 1788u);
  std::size_t correct = 0;
  double same_place = 0, other = 0;
  std::vector<std::uint32_t> dist(summer.rows());
  for (std::size_t q = 0; q < winter.rows(); ++q) {
    hamming_one_to_many(winter.code(q), summer, dist.data());
    std::size_t best = 0;
    for (std::size_t r = 1; r < dist.size(); ++r)
      if (dist[r] < dist[best]) best = r;
    correct += (best + 1 >= q && best <= q + 1);
    same_place += dist[q];
    other += dist[(q + 900) % summer.rows()];
  }
  const double acc = static_cast<double>(correct) / static_cast<double>(winter.rows());
  // Chance is 3 / 1788 = 0.002; the published measurement of this step is 0.07-0.12.
  EXPECT_GT(acc, 0.05) << "single-image accuracy " << acc;
  EXPECT_LT(acc, 0.30) << "single-image accuracy " << acc << " is implausibly high";
  EXPECT_LT(same_place, 0.9 * other) << "same-place codes are not closer than other places";
  std::printf("Nordland winter vs summer, LDB even256, single best image within 1: %.3f\n", acc);
}

}  // namespace
}  // namespace seqloc
