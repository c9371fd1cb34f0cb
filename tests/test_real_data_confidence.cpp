// The answers' confidence on the real Nordland images in ../shared/data (summer map, winter
// query, LDB 256, the constant-speed search, SearchConfig{}): calibrated (binned reliability) and ranking
// (the most confident answers are right), on the whole map and on a map of the first 1200
// summer frames where winter 1200.. lie off the map. Skips when ../shared is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "features/describer.hpp"
#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "io/image_list.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

struct Scored {
  float confidence = 0;
  bool right = false;
};

// Runs the constant-speed search over every winter query against the first `map_frames` summer
// frames; an answer is right when real and within one frame, or hidden for a query off the
// map (its frame beyond the map).
std::vector<Scored> run(const DescriptorMatrix& summer, const DescriptorMatrix& winter,
                        std::size_t map_frames) {
  DescriptorMatrix map = DescriptorMatrix::binary(map_frames, summer.dims());
  for (std::size_t r = 0; r < map_frames; ++r)
    std::copy_n(summer.code(r), summer.words_per_row(), map.mutable_code(r));
  DescriptorCosts costs({&map});
  PlainLayout layout({static_cast<std::uint32_t>(map_frames)});
  const SearchConfig cfg;  // the constant-speed model (SearchConfig{})
  LazySearch search(layout, cfg);
  std::vector<Scored> out;
  for (std::size_t q = 0; q < winter.rows(); ++q) {
    costs.set_query(winter, q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates())
      cands = exhaustive_candidates(costs, layout, cfg.relocalization_candidates);
    const QueryAnswer a = search.step(costs, cands);
    const bool off = q >= map_frames;
    Scored s;
    s.confidence = a.confidence;
    s.right = a.real ? !off && std::llabs(static_cast<long long>(a.match.frame) -
                                          static_cast<long long>(q)) <= 1
                     : off;
    out.push_back(s);
  }
  return out;
}

// Expected calibration error over 10 bins, and every bin of at least 100 answers within
// 0.1 of its share right.
void expect_calibrated(const std::vector<Scored>& s, const char* what) {
  double ece = 0;
  for (int b = 0; b < 10; ++b) {
    double n = 0, conf = 0, right = 0;
    for (const Scored& x : s) {
      const int bin = std::min(9, static_cast<int>(x.confidence * 10));
      if (bin != b) continue;
      n += 1;
      conf += x.confidence;
      right += x.right;
    }
    if (n == 0) continue;
    const double gap = std::abs(conf / n - right / n);
    ece += gap * n / static_cast<double>(s.size());
    std::printf("%s: confidence [%.1f, %.1f): %4.0f answers, mean %.2f, right %.2f\n", what,
                b / 10.0, (b + 1) / 10.0, n, conf / n, right / n);
    if (n >= 100) {
      EXPECT_LE(gap, 0.1) << what << ", bin " << b;
    }
  }
  std::printf("%s: expected calibration error %.3f\n", what, ece);
  EXPECT_LE(ece, 0.05) << what;
}

TEST(RealData, NordlandConfidenceIsCalibratedAndRanksTheAnswers) {
  const std::string base = test::shared_dir() + "/data/nordland_summer_winter";
  if (!std::filesystem::exists(base + "/summer")) {
    GTEST_SKIP() << "no " << base << " (../shared absent): real-data test skipped";
  }
  const Describer d{DescriptorConfig{}};
  const auto summer = describe_images(d, list_images(base + "/summer")).descriptors;
  const auto winter = describe_images(d, list_images(base + "/winter")).descriptors;

  const auto whole = run(summer, winter, summer.rows());
  expect_calibrated(whole, "whole map");
  // Ranking: the answers of confidence >= 0.99 are all right, and they are most answers
  // (measured 0.93 of them; the bar for recall at 100% precision is 0.8).
  std::size_t sure = 0, sure_right = 0;
  for (const Scored& x : whole)
    if (x.confidence >= 0.99f) {
      ++sure;
      sure_right += x.right;
    }
  EXPECT_EQ(sure_right, sure);
  EXPECT_GE(static_cast<double>(sure), 0.85 * static_cast<double>(whole.size()));

  // Off the map (winter 1200..1787): its answers are real (the constant-speed model answers "no
  // match" only by node cost), so they are wrong, and their confidence must say so.
  const auto part = run(summer, winter, 1200);
  expect_calibrated(part, "map of summer 1-1200");
  double off_conf = 0;
  for (std::size_t q = 1200; q < part.size(); ++q) off_conf += part[q].confidence;
  off_conf /= static_cast<double>(part.size() - 1200);
  std::printf("mean confidence of the off-map answers %.3f\n", off_conf);
  EXPECT_LT(off_conf, 0.3);
}

}  // namespace
}  // namespace seqloc
