// The exact-scan candidate index against a plain sort of every distance.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "hashing/candidate_index.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::random_codes;

std::vector<Candidate> plain(const std::vector<const DescriptorMatrix*>& seqs,
                             const DescriptorMatrix& q, std::size_t row, std::size_t k) {
  std::vector<Candidate> all;
  for (std::uint32_t t = 0; t < seqs.size(); ++t)
    for (std::uint32_t j = 0; j < seqs[t]->rows(); ++j) {
      std::uint32_t d = 0;
      for (std::size_t b = 0; b < q.dims(); ++b) d += q.bit(row, b) != seqs[t]->bit(j, b);
      all.push_back({{t, j}, static_cast<float>(d)});
    }
  std::sort(all.begin(), all.end(), [](const Candidate& a, const Candidate& b) {
    return a.distance != b.distance ? a.distance < b.distance : a.frame < b.frame;
  });
  all.resize(std::min(k, all.size()));
  return all;
}

TEST(CandidateIndex, ExactScanEqualsAPlainSortIncludingTies) {
  // 40-bit codes: many equal distances, so the tie rule (sequence, frame) is exercised.
  const DescriptorMatrix a = random_codes(300, 40, 1), b = random_codes(150, 40, 2);
  const DescriptorMatrix q = random_codes(20, 40, 3);
  ExactScanIndex index;
  index.add_sequence(a);
  index.add_sequence(b);
  EXPECT_EQ(index.size(), 450u);
  for (std::size_t k : {1u, 7u, 50u}) {
    for (std::size_t r = 0; r < q.rows(); ++r) {
      const auto got = index.search(q, r, k);
      const auto want = plain({&a, &b}, q, r, k);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].frame, want[i].frame) << "k " << k << " row " << r << " rank " << i;
        EXPECT_EQ(got[i].distance, want[i].distance);
      }
    }
  }
}

TEST(CandidateIndex, EdgeCasesGiveClearAnswers) {
  ExactScanIndex empty;
  const DescriptorMatrix q = random_codes(1, 256, 4);
  EXPECT_TRUE(empty.search(q, 0, 5).empty());
  const DescriptorMatrix a = random_codes(3, 256, 5);
  ExactScanIndex index;
  index.add_sequence(a);
  EXPECT_EQ(index.search(q, 0, 10).size(), 3u);  // k larger than the map
  EXPECT_TRUE(index.search(q, 0, 0).empty());
  EXPECT_THROW(index.search(random_codes(1, 128, 6), 0, 3), Error);
  EXPECT_THROW(index.add_sequence(random_codes(2, 64, 7)), Error);
  EXPECT_THROW(make_candidate_index("lsh-magic", FloatMetric::L2), Error);
}

TEST(CandidateIndex, FloatVectorsUseTheConfiguredMetric) {
  DescriptorMatrix refs = DescriptorMatrix::floats(3, 2);
  refs.mutable_vec(0)[0] = 1;                              // (1, 0)
  refs.mutable_vec(1)[0] = 10;                             // (10, 0): same direction, far
  refs.mutable_vec(2)[0] = 1, refs.mutable_vec(2)[1] = 1;  // (1, 1)
  DescriptorMatrix q = DescriptorMatrix::floats(1, 2);
  q.mutable_vec(0)[0] = 2;
  ExactScanIndex l2(FloatMetric::L2), cosine(FloatMetric::Cosine);
  l2.add_sequence(refs);
  cosine.add_sequence(refs);
  EXPECT_EQ(l2.search(q, 0, 1)[0].frame.frame, 0u);
  const auto c = cosine.search(q, 0, 2);  // frames 0 and 1 both at cosine distance 0
  EXPECT_EQ(c[0].frame.frame, 0u);
  EXPECT_EQ(c[1].frame.frame, 1u);
}

}  // namespace
// Up to `scan` frames the kd-trees and LSH tables are never read (the search scans): build()
// makes none of them, and the candidates are the exact scan's.
TEST(CandidateIndex, IndexesOfMapsTheySearchByScanningBuildNothing) {
  const DescriptorMatrix v = test::unit_vectors(500, 32, 3);
  for (const char* spec : {"kdtree:trees=4,scan=2000", "lsh:tables=6,key=12,scan=2000"}) {
    auto small = make_candidate_index(spec, FloatMetric::L2);
    small->add_sequence(v);
    small->build();
    auto forced = make_candidate_index(std::string(spec).replace(std::string(spec).find("2000"), 4, "0"),
                                       FloatMetric::L2);
    forced->add_sequence(v);
    forced->build();
    EXPECT_LT(small->memory_bytes() * 4, forced->memory_bytes()) << spec;
    auto exact = make_candidate_index("exact", FloatMetric::L2);
    exact->add_sequence(v);
    const auto a = small->search(v, 7, 5), b = exact->search(v, 7, 5);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].frame, b[k].frame) << spec;
  }
}

}  // namespace seqloc
