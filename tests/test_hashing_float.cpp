// The kd-tree candidate index for float vectors against the exact scan.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "hashing/candidate_index.hpp"
#include "hashing/kdtree_index.hpp"
#include "hashing/lsh_index.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::unit_vectors;

// Map vectors plus Gaussian noise of norm about 0.5: a true near neighbour exists.
DescriptorMatrix planted(const DescriptorMatrix& map, std::size_t n, std::uint64_t seed) {
  DescriptorMatrix q = DescriptorMatrix::floats(n, map.dims());
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0, 0.5f / std::sqrt(static_cast<float>(map.dims())));
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = rng() % map.rows();
    for (std::size_t d = 0; d < map.dims(); ++d) q.mutable_vec(i)[d] = map.vec(r)[d] + g(rng);
  }
  return q;
}

TEST(KdTreeIndex, SmallMapsGiveTheExactAnswer) {
  const DescriptorMatrix a = unit_vectors(300, 256, 1), b = unit_vectors(200, 256, 2);
  const DescriptorMatrix q = unit_vectors(10, 256, 3);
  for (FloatMetric metric : {FloatMetric::L2, FloatMetric::Cosine, FloatMetric::L1}) {
    ExactScanIndex exact(metric);
    auto tree = make_candidate_index("kdtree", metric);
    for (CandidateIndex* i : {static_cast<CandidateIndex*>(&exact), tree.get()})
      i->add_sequence(a), i->add_sequence(b);
    for (std::size_t r = 0; r < q.rows(); ++r) {
      const auto got = tree->search(q, r, 10), want = exact.search(q, r, 10);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].frame, want[i].frame);
    }
  }
}

TEST(KdTreeIndex, RecallAtTenOnALargerRandomMapIsAboveTheBound) {
  // 20k x 256 unit vectors, 200 planted queries; bound 0.95 (measured 1.0) looking at
  // 256 of the 20k vectors.
  const DescriptorMatrix a = unit_vectors(20'000, 256, 4);
  const DescriptorMatrix q = planted(a, 200, 5);
  KdTreeIndex tree(KdTreeParams{4, 256, 8, 1, 0}, FloatMetric::L2);
  ExactScanIndex exact;
  tree.add_sequence(a), exact.add_sequence(a);
  std::size_t hit = 0;
  for (std::size_t r = 0; r < q.rows(); ++r) {
    const Candidate nearest = exact.search(q, r, 1)[0];
    const auto got = tree.search(q, r, 10);
    hit += std::any_of(got.begin(), got.end(),
                       [&](const Candidate& c) { return c.frame == nearest.frame; });
    EXPECT_LT(tree.last_search_cost(), 300u);
  }
  EXPECT_GE(static_cast<double>(hit) / static_cast<double>(q.rows()), 0.95);
}

TEST(KdTreeIndex, EdgeCasesAndReproducibility) {
  KdTreeIndex empty(KdTreeParams{}, FloatMetric::L2);
  EXPECT_TRUE(empty.search(DescriptorMatrix::floats(1, 64), 0, 3).empty());
  const DescriptorMatrix a = unit_vectors(5, 64, 6);
  KdTreeIndex tiny(KdTreeParams{2, 4, 1, 1, 0}, FloatMetric::L2);
  tiny.add_sequence(a);
  EXPECT_EQ(tiny.search(unit_vectors(1, 64, 7), 0, 10).size(), 5u);  // k larger than the map
  EXPECT_THROW(tiny.search(unit_vectors(1, 32, 8), 0, 3), Error);
  EXPECT_THROW(tiny.search(DescriptorMatrix::binary(1, 64), 0, 3), Error);
  EXPECT_THROW(tiny.add_sequence(unit_vectors(2, 32, 9)), Error);
  EXPECT_THROW(tiny.add_sequence(DescriptorMatrix::binary(2, 64)), Error);
  // Two separately built indices over the same map: the same candidates.
  const DescriptorMatrix m = unit_vectors(5'000, 128, 10), q = unit_vectors(30, 128, 11);
  auto one = make_candidate_index("kdtree:trees=2,checks=32,scan=0", FloatMetric::L2);
  auto two = make_candidate_index("kdtree:trees=2,checks=32,scan=0", FloatMetric::L2);
  one->add_sequence(m), two->add_sequence(m);
  for (std::size_t r = 0; r < q.rows(); ++r) {
    const auto x = one->search(q, r, 10), y = two->search(q, r, 10);
    ASSERT_EQ(x.size(), y.size());
    for (std::size_t i = 0; i < x.size(); ++i) EXPECT_EQ(x[i].frame, y[i].frame);
  }
}

// LSH on float vectors: sign random projections as keys, re-ranked by the float metric.
TEST(LshIndexFloat, SignRandomProjectionsFindThePlantedNeighbourAndAreSeeded) {
  const DescriptorMatrix a = unit_vectors(20'000, 128, 21);
  const DescriptorMatrix q = planted(a, 200, 22);
  for (FloatMetric metric : {FloatMetric::L2, FloatMetric::Cosine}) {
    LshIndex lsh(LshParams{8, 10, 1, 4, 0}, metric), again(LshParams{8, 10, 1, 4, 0}, metric);
    LshIndex other(LshParams{8, 10, 1, 5, 0}, metric);
    ExactScanIndex exact(metric);
    for (CandidateIndex* i : {static_cast<CandidateIndex*>(&lsh), static_cast<CandidateIndex*>(&again),
                              static_cast<CandidateIndex*>(&other), static_cast<CandidateIndex*>(&exact)})
      i->add_sequence(a);
    std::size_t hit = 0, looked = 0, differ = 0;
    for (std::size_t r = 0; r < q.rows(); ++r) {
      const auto got = lsh.search(q, r, 10), want = exact.search(q, r, 10);
      hit += std::any_of(got.begin(), got.end(), [&](const Candidate& c) { return c.frame == want[0].frame; });
      looked += lsh.last_search_cost();
      // Distances are the metric's own: the first candidate found is at the exact distance.
      if (got[0].frame == want[0].frame) {
        EXPECT_EQ(got[0].distance, want[0].distance);
      }
      const auto same = again.search(q, r, 10);
      for (std::size_t k = 0; k < got.size(); ++k) EXPECT_EQ(same[k].frame, got[k].frame);
      const auto o = other.search(q, r, 10);
      differ += lsh.last_search_cost() != other.last_search_cost();
      (void)o;
    }
    EXPECT_GE(hit, 190u);                  // recall@10 >= 0.95
    EXPECT_LT(looked, q.rows() * 20'000 / 4);  // a quarter of the map at most, on average
    EXPECT_GT(differ, 0u);                 // another seed, other tables
  }
}

}  // namespace
}  // namespace seqloc
