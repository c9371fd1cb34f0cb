// Every fast Hamming kernel against the scalar reference (and the scalar reference against
// a bit-by-bit count), and the Eigen float distances against plain double loops.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "features/distance.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::random_codes;

std::vector<HammingKernel> kernels_to_test() {
  std::vector<HammingKernel> k = available_hamming_kernels();
  k.push_back(HammingKernel::Auto);
  return k;
}

const std::size_t kBitLengths[] = {1,   63,  64,  65,  128, 192,  256, 320,
                                   384, 448, 512, 576, 768, 1386, 4096};
const std::size_t kRowCounts[] = {0, 1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 33, 100, 257};

TEST(distanceHamming, ScalarMatchesBitByBitCount) {
  for (std::size_t bits : kBitLengths) {
    const DescriptorMatrix q = random_codes(1, bits, 7 + bits);
    const DescriptorMatrix r = random_codes(20, bits, 11 + bits);
    const auto d = hamming_one_to_many(q.code(0), r, HammingKernel::Scalar);
    for (std::size_t i = 0; i < r.rows(); ++i) {
      std::uint32_t expected = 0;
      for (std::size_t b = 0; b < bits; ++b) expected += q.bit(0, b) != r.bit(i, b);
      EXPECT_EQ(d[i], expected) << bits << " bits, row " << i;
    }
  }
}

TEST(distanceHamming, EveryKernelMatchesScalarOneToMany) {
  for (std::size_t bits : kBitLengths) {
    for (std::size_t rows : kRowCounts) {
      const DescriptorMatrix q = random_codes(1, bits, 1000 * bits + rows);
      const DescriptorMatrix r = random_codes(rows, bits, 7000 * bits + rows);
      const auto expected = hamming_one_to_many(q.code(0), r, HammingKernel::Scalar);
      for (HammingKernel k : kernels_to_test()) {
        // One guard value past the end catches a kernel writing too far.
        std::vector<std::uint32_t> got(rows + 1, 0xDEADBEEF);
        hamming_one_to_many(q.code(0), r, got.data(), k);
        EXPECT_EQ(got.back(), 0xDEADBEEF) << to_string(k) << " wrote past the end";
        got.pop_back();
        EXPECT_EQ(got, expected) << to_string(k) << ", " << bits << " bits, " << rows << " rows";
      }
    }
  }
}

TEST(distanceHamming, ExtremeCodes) {
  for (std::size_t bits : kBitLengths) {
    DescriptorMatrix zeros = DescriptorMatrix::binary(9, bits);
    DescriptorMatrix ones = DescriptorMatrix::binary(1, bits);
    for (std::size_t b = 0; b < bits; ++b) ones.set_bit(0, b, true);
    for (HammingKernel k : kernels_to_test()) {
      for (std::uint32_t d : hamming_one_to_many(ones.code(0), zeros, k)) EXPECT_EQ(d, bits);
      for (std::uint32_t d : hamming_one_to_many(zeros.code(0), zeros, k)) EXPECT_EQ(d, 0u);
      EXPECT_EQ(hamming_distance(ones.code(0), zeros.code(3), ones.words_per_row(), k), bits);
    }
  }
}

TEST(distanceHamming, UnalignedRowsAndQuery) {
  // Wrapped memory (a memory-mapped file) need not be 64-byte aligned.
  for (std::size_t bits : {64, 256, 1386}) {
    const DescriptorMatrix src = random_codes(41, bits, bits);
    const std::size_t words = src.words_per_row();
    std::vector<std::uint64_t> buffer(1 + src.rows() * words);
    std::memcpy(buffer.data() + 1, src.data(), src.size_bytes());
    const DescriptorMatrix view =
        DescriptorMatrix::wrap_binary(buffer.data() + 1, src.rows(), bits, nullptr);
    const auto expected = hamming_one_to_many(src.code(5), src, HammingKernel::Scalar);
    for (HammingKernel k : kernels_to_test())
      EXPECT_EQ(hamming_one_to_many(view.code(5), view, k), expected) << to_string(k);
  }
}

TEST(distanceHamming, ManyToManyMatchesOneToMany) {
  for (std::size_t bits : {1, 65, 256, 1386}) {
    for (std::size_t rows : {0, 1, 17, 3000}) {
      const DescriptorMatrix q = random_codes(13, bits, bits + 1);
      const DescriptorMatrix r = random_codes(rows, bits, bits + 2);
      for (HammingKernel k : kernels_to_test()) {
        const HammingMatrix m = hamming_many_to_many(q, r, k);
        ASSERT_EQ(m.rows(), 13);
        ASSERT_EQ(static_cast<std::size_t>(m.cols()), rows);
        for (std::size_t i = 0; i < q.rows(); ++i) {
          const auto expected = hamming_one_to_many(q.code(i), r, HammingKernel::Scalar);
          for (std::size_t j = 0; j < rows; ++j)
            ASSERT_EQ(m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)), expected[j])
                << to_string(k) << ", " << bits << " bits";
        }
      }
    }
  }
}

TEST(distanceHamming, NamesAndAvailability) {
  for (HammingKernel k : {HammingKernel::Auto, HammingKernel::Scalar, HammingKernel::Popcnt,
                          HammingKernel::Avx2, HammingKernel::Avx512})
    EXPECT_EQ(parse_hamming_kernel(to_string(k)), k);
  EXPECT_THROW(parse_hamming_kernel("sse9"), Error);
  EXPECT_TRUE(hamming_kernel_available(HammingKernel::Scalar));
  EXPECT_NE(resolve_hamming_kernel(HammingKernel::Auto), HammingKernel::Auto);
  for (HammingKernel k : {HammingKernel::Popcnt, HammingKernel::Avx2, HammingKernel::Avx512}) {
    if (hamming_kernel_available(k))
      EXPECT_EQ(resolve_hamming_kernel(k), k);
    else
      EXPECT_THROW(resolve_hamming_kernel(k), Error);
  }
}

TEST(distanceHamming, RejectsWrongInputs) {
  const DescriptorMatrix f = DescriptorMatrix::floats(3, 8);
  const DescriptorMatrix a = random_codes(3, 256, 1);
  const DescriptorMatrix b = random_codes(3, 255, 2);
  std::uint32_t out[3];
  EXPECT_THROW(hamming_one_to_many(a.code(0), f, out), Error);
  EXPECT_THROW(hamming_many_to_many(a, b), Error);
  EXPECT_THROW(hamming_many_to_many(a, f), Error);
  EXPECT_THROW(hamming_one_to_many(a.code(0), a.code(0), 1, 0, out), Error);
}

// ---------------------------------------------------------------- float distances

DescriptorMatrix random_floats(std::size_t rows, std::size_t dims, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.5f, 1.0f);
  DescriptorMatrix m = DescriptorMatrix::floats(rows, dims);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t c = 0; c < dims; ++c) m.mutable_vec(r)[c] = normal(rng);
  return m;
}

double plain_distance(const float* a, const float* b, std::size_t dims, FloatMetric metric) {
  double l2 = 0, l1 = 0, dot = 0, na = 0, nb = 0;
  for (std::size_t i = 0; i < dims; ++i) {
    const double x = a[i], y = b[i];
    l2 += (x - y) * (x - y);
    l1 += std::abs(x - y);
    dot += x * y;
    na += x * x;
    nb += y * y;
  }
  switch (metric) {
    case FloatMetric::L2:
      return std::sqrt(l2);
    case FloatMetric::L1:
      return l1;
    case FloatMetric::Cosine:
      return na == 0 || nb == 0 ? 1.0 : 1.0 - dot / std::sqrt(na * nb);
  }
  return 0;
}

// Float sums of `dims` terms: a relative error of a few ulp per term at worst.
double tolerance(double expected, std::size_t dims, FloatMetric metric) {
  const double scale = metric == FloatMetric::Cosine ? 1.0 : std::max(1.0, std::abs(expected));
  return 1e-6 * static_cast<double>(dims + 10) * scale;
}

TEST(distanceFloat, MatchPlainLoops) {
  for (std::size_t dims : {1, 3, 16, 63, 256, 4096}) {
    const DescriptorMatrix q = random_floats(5, dims, dims);
    const DescriptorMatrix r = random_floats(37, dims, dims + 1);
    for (FloatMetric m : {FloatMetric::L2, FloatMetric::Cosine, FloatMetric::L1}) {
      const FloatDistanceMatrix all = float_many_to_many(q, r, m);
      ASSERT_EQ(all.rows(), 5);
      ASSERT_EQ(all.cols(), 37);
      for (std::size_t i = 0; i < q.rows(); ++i) {
        const std::vector<float> one = float_one_to_many(q.vec(i), r, m);
        for (std::size_t j = 0; j < r.rows(); ++j) {
          const double expected = plain_distance(q.vec(i), r.vec(j), dims, m);
          const double tol = tolerance(expected, dims, m);
          EXPECT_NEAR(one[j], expected, tol) << to_string(m) << " dims " << dims;
          // The product form loses up to sqrt(eps) * |q| on L2 near 0; far from 0 it is tight.
          EXPECT_NEAR(all(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)), expected,
                      10 * tol)
              << to_string(m) << " dims " << dims;
          EXPECT_NEAR(float_distance(q.vec(i), r.vec(j), dims, m), expected, tol);
        }
      }
    }
  }
}

TEST(distanceFloat, IdenticalAndZeroVectors) {
  DescriptorMatrix m = random_floats(3, 64, 5);
  std::fill(m.mutable_vec(2), m.mutable_vec(2) + 64, 0.0f);
  const std::vector<float> l2 = float_one_to_many(m.vec(0), m, FloatMetric::L2);
  EXPECT_EQ(l2[0], 0.0f);
  const std::vector<float> cos = float_one_to_many(m.vec(0), m, FloatMetric::Cosine);
  EXPECT_NEAR(cos[0], 0.0f, 1e-6);
  EXPECT_EQ(cos[2], 1.0f);  // zero vector: distance 1 by definition
  EXPECT_EQ(float_one_to_many(m.vec(2), m, FloatMetric::Cosine)[2], 1.0f);
  const FloatDistanceMatrix all = float_many_to_many(m, m, FloatMetric::Cosine);
  EXPECT_EQ(all(2, 0), 1.0f);
  EXPECT_EQ(all(2, 2), 1.0f);
  const FloatDistanceMatrix all_l2 = float_many_to_many(m, m, FloatMetric::L2);
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(all_l2(i, i), 0.0f);  // clamped, never NaN
    EXPECT_LT(all_l2(i, i), 1e-2f);
  }
  // Opposite vectors: cosine distance 2.
  DescriptorMatrix opp = DescriptorMatrix::floats(2, 4);
  for (int c = 0; c < 4; ++c) {
    opp.mutable_vec(0)[c] = static_cast<float>(c + 1);
    opp.mutable_vec(1)[c] = -static_cast<float>(c + 1);
  }
  EXPECT_NEAR(float_one_to_many(opp.vec(0), opp, FloatMetric::Cosine)[1], 2.0f, 1e-6);
}

TEST(distanceFloat, EmptyAndWrongInputs) {
  const DescriptorMatrix q = random_floats(2, 8, 1);
  const DescriptorMatrix none = DescriptorMatrix::floats(0, 8);
  EXPECT_TRUE(float_one_to_many(q.vec(0), none, FloatMetric::L2).empty());
  EXPECT_EQ(float_many_to_many(q, none, FloatMetric::Cosine).cols(), 0);
  EXPECT_EQ(float_many_to_many(none, q, FloatMetric::L1).rows(), 0);
  const DescriptorMatrix other = random_floats(2, 9, 1);
  EXPECT_THROW(float_many_to_many(q, other, FloatMetric::L2), Error);
  const DescriptorMatrix codes = DescriptorMatrix::binary(2, 64);
  EXPECT_THROW(float_many_to_many(q, codes, FloatMetric::L2), Error);
  EXPECT_THROW(float_one_to_many(q.vec(0), codes, FloatMetric::L2), Error);
  EXPECT_EQ(parse_float_metric("sad"), FloatMetric::L1);
  EXPECT_EQ(parse_float_metric(to_string(FloatMetric::Cosine)), FloatMetric::Cosine);
  EXPECT_THROW(parse_float_metric("l3"), Error);
}

}  // namespace
}  // namespace seqloc
