// candidate_index: auto (the index chosen by the map) and relocalization_confidence (the
// index asked when the search is unsure): the choices by map size, the exact answers on
// small maps, the name the Localizer reports, and fewer index queries at the same accuracy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "engine/localizer.hpp"
#include "hashing/auto_index.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::unit_vectors;
using test::vector_map;

TEST(AutoIndex, ChoosesExactForSmallMapsAndASizedIndexForBigOnes) {
  using K = DescriptorKind;
  EXPECT_EQ(auto_index_spec(K::Binary, 256, 1788), "exact");
  EXPECT_EQ(auto_index_spec(K::Binary, 256, 20'000), "exact");
  EXPECT_EQ(auto_index_spec(K::Binary, 256, 25'000), "lsh:tables=6,key=9,probe=1");
  EXPECT_EQ(auto_index_spec(K::Binary, 256, 100'000), "lsh:tables=6,key=13,probe=1");
  EXPECT_EQ(auto_index_spec(K::Binary, 256, 1'000'000), "lsh:tables=8,key=20,probe=1");
  // Nordland's thumbnail floats (1788 x 2048, also two such sequences): scanned.
  EXPECT_EQ(auto_index_spec(K::Float, 2048, 1788), "exact");
  EXPECT_EQ(auto_index_spec(K::Float, 2048, 2 * 1788), "exact");
  EXPECT_EQ(auto_index_spec(K::Float, 64, 200'000), "exact");  // 12.8M floats
  EXPECT_EQ(auto_index_spec(K::Float, 512, 100'000), "kdtree:trees=4,checks=256");
  EXPECT_EQ(auto_index_spec(K::Float, 4096, 100'000), "kdtree:trees=4,checks=256");
  EXPECT_EQ(auto_index_spec(K::Float, 512, 1'000'000), "kdtree:trees=4,checks=1024");
  // PQ codes: the scan of the codes (kd-trees over decoded codes measured far worse).
  EXPECT_EQ(auto_index_spec(K::Float, 4096, 1'000'000, true), "exact");
  EXPECT_EQ(auto_index_spec(K::Float, 4096, 100'000, false), "kdtree:trees=4,checks=256");
  // Every choice is a string the factory takes.
  for (std::size_t frames : {1'000u, 25'000u, 100'000u, 1'000'000u}) {
    EXPECT_NO_THROW(make_candidate_index(auto_index_spec(K::Binary, 256, frames), FloatMetric::L2));
    EXPECT_NO_THROW(make_candidate_index(auto_index_spec(K::Float, 4096, frames), FloatMetric::L2));
  }
  EXPECT_THROW(make_candidate_index("auto:key=3", FloatMetric::L2), Error);
}

TEST(AutoIndex, SmallMapsGiveTheExactScansAnswersAndSaySo) {
  const DescriptorMatrix a = unit_vectors(900, 128, 1), b = unit_vectors(800, 128, 2);
  const DescriptorMatrix q = unit_vectors(20, 128, 3);
  auto index = make_candidate_index("auto", FloatMetric::Cosine);
  EXPECT_EQ(index->name(), "auto");
  ExactScanIndex exact(FloatMetric::Cosine);
  index->add_sequence(a), index->add_sequence(b), exact.add_sequence(a), exact.add_sequence(b);
  EXPECT_EQ(index->name(), "auto -> exact");
  for (std::size_t r = 0; r < q.rows(); ++r) {
    const auto got = index->search(q, r, 10), want = exact.search(q, r, 10);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].frame, want[i].frame);
      EXPECT_EQ(got[i].distance, want[i].distance);
    }
  }
  EXPECT_THROW(index->add_sequence(unit_vectors(5, 64, 4)), Error);
}


TEST(AutoIndex, TheLocalizerReportsTheChoiceAndABigBinaryMapGetsLsh) {
  const Map small = vector_map(unit_vectors(1'000, 64, 5));
  LocalizerConfig cfg;  // the defaults: candidate_index auto
  EXPECT_EQ(cfg.candidate_index, "auto");
  EXPECT_EQ(Localizer(small, cfg).candidate_index_name(), "auto -> exact");
  std::mt19937_64 rng(6);
  DescriptorMatrix codes = DescriptorMatrix::binary(30'000, 256);
  for (std::size_t r = 0; r < codes.rows(); ++r)
    for (int w = 0; w < 4; ++w) codes.mutable_code(r)[w] = rng();
  auto index = make_candidate_index("auto", FloatMetric::L2);
  index->add_sequence(codes);
  EXPECT_EQ(index->name().rfind("auto -> lsh:tables=6,key=9,probe=1", 0), 0u) << index->name();
  // A map frame with 1/16 of its bits flipped: found as the nearest.
  DescriptorMatrix q = DescriptorMatrix::binary(1, 256);
  for (int w = 0; w < 4; ++w) q.mutable_code(0)[w] = codes.code(1234)[w] ^ (rng() & rng() & rng() & rng());
  const auto got = index->search(q, 0, 10);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got[0].frame.frame, 1234u);
}

// A stream along a map of random unit vectors (each query its frame plus noise of norm 0.3),
// with and without relocalization_confidence: how often the index is asked, how many answers
// are within 2 frames.
struct ScheduleRun {
  std::size_t asked = 0, right = 0;
};
ScheduleRun run_schedule(const Map& map, const DescriptorMatrix& queries,
                         const std::vector<std::size_t>& truth, float gate) {
  LocalizerConfig cfg;
  cfg.search.relocalization_confidence = gate;
  Localizer loc(map, cfg);
  ScheduleRun r;
  for (std::size_t q = 0; q < queries.rows(); ++q) {
    const LocalizeResult a = loc.localize(queries, q);
    r.asked += a.candidates_searched;
    const std::size_t d = a.match.frame > truth[q] ? a.match.frame - truth[q] : truth[q] - a.match.frame;
    r.right += a.matched && d <= 2;
  }
  return r;
}

TEST(RelocalizationConfidence, AsksTheIndexLessOftenAtTheSameAccuracy) {
  const DescriptorMatrix m = unit_vectors(3'000, 64, 7);
  const Map map = vector_map(m);
  std::mt19937_64 rng(8);
  std::normal_distribution<float> g(0, 0.3f / 8.0f);
  DescriptorMatrix queries = DescriptorMatrix::floats(1'000, 64);
  std::vector<std::size_t> truth;
  for (std::size_t q = 0; q < queries.rows(); ++q) {
    truth.push_back(500 + q);
    for (std::size_t d = 0; d < 64; ++d) queries.mutable_vec(q)[d] = m.vec(500 + q)[d] + g(rng);
  }
  const ScheduleRun fixed = run_schedule(map, queries, truth, 0.0f);
  const ScheduleRun gated = run_schedule(map, queries, truth, 0.9f);
  EXPECT_GE(fixed.asked, queries.rows() / 2);  // every second query
  EXPECT_LT(gated.asked, fixed.asked / 4);      // a confident track asks rarely
  EXPECT_GE(gated.asked, 1u);                   // the start asks
  EXPECT_GE(fixed.right, queries.rows() * 95 / 100);
  EXPECT_GE(gated.right + 5, fixed.right);      // at the same accuracy (5 answers in 1000)
  LocalizerConfig bad;
  bad.search.relocalization_confidence = 1.5f;
  EXPECT_THROW(Localizer(map, bad), Error);
}

}  // namespace
}  // namespace seqloc
