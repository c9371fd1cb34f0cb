// The streaming diagonal sums of ABLE-M against the plain concatenation of L codes.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "features/sequence_distance.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::random_codes;

// S(i, j) straight from the definition, one bit at a time.
std::uint32_t definition(const DescriptorMatrix& q, const DescriptorMatrix& r, std::size_t i,
                         std::size_t j, std::size_t length) {
  if (i + 1 < length || j + 1 < length) return kInvalidSequenceDistance;
  std::uint32_t sum = 0;
  for (std::size_t k = 0; k < length; ++k)
    for (std::size_t b = 0; b < q.dims(); ++b) sum += q.bit(i - k, b) != r.bit(j - k, b);
  return sum;
}

TEST(sequenceConcatenate, BitExactLayout) {
  for (std::size_t bits : {1, 7, 64, 100, 256}) {
    const DescriptorMatrix codes = random_codes(12, bits, bits);
    for (std::size_t length : {1, 2, 5, 12, 13}) {
      const DescriptorMatrix cat = concatenate_sequences(codes, length);
      ASSERT_EQ(cat.dims(), bits * length);
      ASSERT_EQ(cat.rows(), length <= 12 ? 12 - length + 1 : 0);
      for (std::size_t k = 0; k < cat.rows(); ++k) {
        for (std::size_t f = 0; f < length; ++f)
          for (std::size_t b = 0; b < bits; ++b)
            ASSERT_EQ(cat.bit(k, f * bits + b), codes.bit(k + f, b));
        // Unused high bits of the last word stay zero.
        for (std::size_t b = cat.dims(); b < cat.words_per_row() * 64; ++b)
          ASSERT_EQ((cat.code(k)[b / 64] >> (b % 64)) & 1, 0u);
      }
    }
  }
}

TEST(sequenceDistance, DiagonalSumsEqualConcatenation) {
  for (std::size_t bits : {64, 100, 256}) {
    for (std::size_t length : {1, 2, 10, 37}) {
      for (std::size_t refs : {0, 1, 5, 36, 37, 38, 120}) {
        const DescriptorMatrix q = random_codes(60, bits, bits * 1000 + length);
        const DescriptorMatrix r = random_codes(refs, bits, bits * 7 + refs);
        const HammingMatrix diag = sequence_distance_matrix(q, r, length);
        const HammingMatrix cat = sequence_distance_matrix_by_concatenation(q, r, length);
        ASSERT_EQ(diag.rows(), 60);
        ASSERT_EQ(static_cast<std::size_t>(diag.cols()), refs);
        ASSERT_TRUE(diag == cat) << bits << " bits, L " << length << ", " << refs << " refs";
        for (std::size_t j = 0; j < refs; ++j)
          EXPECT_EQ(diag(59, static_cast<Eigen::Index>(j)), definition(q, r, 59, j, length));
      }
    }
  }
}

TEST(sequenceDistance, StreamRowsAndInvalidCells) {
  const std::size_t length = 37;
  const DescriptorMatrix q = random_codes(50, 256, 3);
  const DescriptorMatrix r = random_codes(80, 256, 4);
  for (HammingKernel k : available_hamming_kernels()) {
    SequenceDistanceStream stream(r, length, k);
    for (std::size_t i = 0; i < q.rows(); ++i) {
      const std::vector<std::uint32_t> row = stream.push(q.code(i));
      ASSERT_EQ(row.size(), r.rows());
      EXPECT_EQ(stream.frames(), i + 1);
      for (std::size_t j = 0; j < r.rows(); ++j) {
        // Fewer than L frames so far (i < L-1) or at the reference's start (j < L-1).
        if (i + 1 < length || j + 1 < length) {
          ASSERT_EQ(row[j], kInvalidSequenceDistance) << i << ", " << j;
        } else if (j % 9 == 0) {
          ASSERT_EQ(row[j], definition(q, r, i, j, length)) << i << ", " << j;
        }
      }
      const auto per_frame = hamming_one_to_many(q.code(i), r, HammingKernel::Scalar);
      ASSERT_TRUE(std::equal(per_frame.begin(), per_frame.end(), stream.frame_distances()));
    }
  }
}

TEST(sequenceDistance, LongerThanStreamAndReset) {
  const DescriptorMatrix q = random_codes(20, 64, 8);
  const DescriptorMatrix r = random_codes(50, 64, 9);
  SequenceDistanceStream stream(r, 37);
  EXPECT_EQ(stream.frame_distances(), nullptr);
  for (std::size_t i = 0; i < q.rows(); ++i)
    for (std::uint32_t d : stream.push(q.code(i))) EXPECT_EQ(d, kInvalidSequenceDistance);

  SequenceDistanceStream short_one(r, 3);
  std::vector<std::vector<std::uint32_t>> first;
  for (std::size_t i = 0; i < 10; ++i) first.push_back(short_one.push(q.code(i)));
  short_one.reset();
  EXPECT_EQ(short_one.frames(), 0u);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_EQ(short_one.push(q.code(i)), first[i]);
}

TEST(sequenceDistance, RejectsWrongInputs) {
  const DescriptorMatrix r = random_codes(5, 64, 1);
  const DescriptorMatrix f = DescriptorMatrix::floats(5, 4);
  EXPECT_THROW(SequenceDistanceStream(r, 0), Error);
  EXPECT_THROW(SequenceDistanceStream(f, 3), Error);
  EXPECT_THROW(concatenate_sequences(f, 2), Error);
  const DescriptorMatrix other = random_codes(5, 65, 1);
  EXPECT_THROW(sequence_distance_matrix(r, other, 2), Error);
  EXPECT_THROW(sequence_distance_matrix_by_concatenation(r, other, 2), Error);
}

}  // namespace
}  // namespace seqloc
