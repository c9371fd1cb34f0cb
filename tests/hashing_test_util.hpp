#pragma once
// What the candidate-index tests share.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "hashing/candidate_index.hpp"

namespace seqloc::test {

// Two candidate lists equal rank by rank (frame and distance).
inline void expect_same(const std::vector<Candidate>& got, const std::vector<Candidate>& want,
                        const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].frame, want[i].frame) << what << " rank " << i;
    EXPECT_EQ(got[i].distance, want[i].distance) << what << " rank " << i;
  }
}

}  // namespace seqloc::test
