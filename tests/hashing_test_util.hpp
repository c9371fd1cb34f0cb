#pragma once
// What the candidate-index tests share.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "hashing/candidate_index.hpp"

namespace seqloc::test {

// Two candidate lists equal rank by rank (frame, and distance - within `tolerance` when it
// is above 0).
inline void expect_same(const std::vector<Candidate>& got, const std::vector<Candidate>& want,
                        const std::string& what, float tolerance = 0) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame, want[i].frame) << what << " rank " << i;
    if (tolerance > 0)
      EXPECT_NEAR(got[i].distance, want[i].distance, tolerance) << what << " rank " << i;
    else
      EXPECT_EQ(got[i].distance, want[i].distance) << what << " rank " << i;
  }
}

// The index `spec` (L2) over `a` and over `b` - the same vectors stored two ways - gives the
// same 10 candidates for every row of `queries`.
inline void expect_same_index_answers(const std::string& spec, const DescriptorMatrix& a,
                                      const DescriptorMatrix& b, const DescriptorMatrix& queries,
                                      float tolerance = 0) {
  auto x = make_candidate_index(spec, FloatMetric::L2);
  auto y = make_candidate_index(spec, FloatMetric::L2);
  x->add_sequence(a);
  y->add_sequence(b);
  for (std::size_t i = 0; i < queries.rows(); ++i)
    expect_same(x->search(queries, i, 10), y->search(queries, i, 10),
                spec + " query " + std::to_string(i), tolerance);
}

}  // namespace seqloc::test
