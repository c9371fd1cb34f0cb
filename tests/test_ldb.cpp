// LDB: bits pinned on constructed images, the fast integral-image path against a plain
// per-pixel reference, selections, learning.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "features/ldb.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

// Plain reference of descriptors.md steps 1-6: sums by looping over pixels.
std::vector<bool> reference_ldb(const cv::Mat& grey8) {
  cv::Mat img = grey8;
  if (img.size() != cv::Size(64, 64))
    cv::resize(grey8, img, cv::Size(64, 64), 0, 0, cv::INTER_LINEAR);
  cv::Mat blurred;
  cv::GaussianBlur(img, blurred, cv::Size(7, 7), 2.0, 2.0, cv::BORDER_REFLECT_101);
  auto px = [&](int wx, int wy) {
    return static_cast<long>(blurred.at<unsigned char>(3 + wy, 3 + wx));
  };
  std::vector<bool> bits;
  for (int n = 2; n <= 5; ++n) {
    const int s = 60 / n, w = s - 1, h = w / 2;
    std::vector<long> I, dx, dy;
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c) {
        long sum = 0, left = 0, top = 0;
        for (int y = 0; y < w; ++y)
          for (int x = 0; x < w; ++x) {
            const long v = px(1 + c * s + x, 1 + r * s + y);
            sum += v;
            if (x < h) left += v;
            if (y < h) top += v;
          }
        I.push_back(sum);
        dx.push_back(sum - 2 * left);
        dy.push_back(sum - 2 * top);
      }
    for (int i = 0; i < n * n; ++i)
      for (int j = i + 1; j < n * n; ++j) {
        bits.push_back(I[i] > I[j]);
        bits.push_back(dx[i] > dx[j]);
        bits.push_back(dy[i] > dy[j]);
      }
  }
  return bits;
}

std::vector<bool> code_bits(const std::vector<std::uint64_t>& code, std::size_t n) {
  std::vector<bool> b(n);
  for (std::size_t k = 0; k < n; ++k) b[k] = (code[k / 64] >> (k % 64)) & 1u;
  return b;
}

TEST(Ldb, FullStringHas1386BitsInLevelOrder) {
  EXPECT_EQ(full_ldb_selection().size(), 1386u);
  // 3 bits per pair: level 2 has 6 pairs, 3 has 36, 4 has 120, 5 has 300.
  EXPECT_EQ(3 * (6 + 36 + 120 + 300), 1386);
}

TEST(Ldb, ConstantImageGivesAllZeros) {
  cv::Mat flat(64, 64, CV_8UC1, cv::Scalar(137));
  const auto bits = Ldb::full_bits(flat);
  for (std::size_t k = 0; k < bits.size(); ++k) EXPECT_FALSE(bits[k]) << "bit " << k;
}

TEST(Ldb, BrightTopLeftQuadrantPinsLevelTwoIntensityBits) {
  // Cells of level 2: 0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right.
  // Only the top-left quadrant is bright; the image is symmetric about its diagonal,
  // so top-right and bottom-left have exactly equal sums (strict > gives 0), and both
  // receive some blurred light from the bright quadrant that bottom-right does not.
  cv::Mat img(64, 64, CV_8UC1, cv::Scalar(10));
  img(cv::Rect(0, 0, 32, 32)).setTo(250);
  const auto bits = Ldb::full_bits(img);
  // Intensity bits of pairs (0,1) (0,2) (0,3) (1,2) (1,3) (2,3) are bits 0,3,...,15.
  const bool expected[6] = {true, true, true, false, true, true};
  for (int p = 0; p < 6; ++p) EXPECT_EQ(bits[3 * p], expected[p]) << "pair " << p;
  // Swapping bright and dark flips every strict comparison except the tie (1,2).
  cv::Mat inv = 260 - img;
  const auto inv_bits = Ldb::full_bits(inv);
  const bool expected_inv[6] = {false, false, false, false, false, false};
  for (int p = 0; p < 6; ++p) EXPECT_EQ(inv_bits[3 * p], expected_inv[p]) << "pair " << p;
}

TEST(Ldb, VerticalStepPinsIntensityAndGradientBits) {
  // Left half dark, right half bright, every row the same. Then for each cell
  // I = w * r and dy = I - 2 * (top h rows) = (w - 2h) * r, with r the sum of one of
  // its rows. Cell side w is odd on levels 2, 3, 5 (29, 19, 11): there dy = r, so each
  // dy bit equals the intensity bit of the same pair. On level 4 w = 14 is even: dy = 0
  // for every cell and all its dy bits are 0.
  cv::Mat img(64, 64, CV_8UC1, cv::Scalar(20));
  img(cv::Rect(32, 0, 32, 64)).setTo(220);
  const auto bits = Ldb::full_bits(img);
  EXPECT_FALSE(bits[0]);      // I_0 > I_1: dark left vs bright right
  EXPECT_FALSE(bits[3 * 1]);  // I_0 > I_2: same column, a tie
  EXPECT_FALSE(bits[3 * 2]);  // I_0 > I_3
  EXPECT_TRUE(bits[3 * 3]);   // I_1 > I_2: bright top-right vs dark bottom-left
  EXPECT_FALSE(bits[3 * 4]);  // I_1 > I_3: a tie
  EXPECT_FALSE(bits[3 * 5]);  // I_2 > I_3
  const std::size_t level4_first = 3 * (6 + 36), level4_end = level4_first + 3 * 120;
  for (std::size_t k = 0; k < bits.size(); k += 3) {
    if (k >= level4_first && k < level4_end)
      EXPECT_FALSE(bits[k + 2]) << "level-4 dy bit " << k + 2;
    else
      EXPECT_EQ(bits[k + 2], bits[k]) << "dy bit " << k + 2;
  }
}

TEST(Ldb, IntegralPathEqualsPlainReferenceOnRandomImages) {
  for (int seed = 1; seed <= 12; ++seed) {
    cv::Mat img = test::random_image(64, 64, CV_8UC1, seed);
    if (seed % 3 == 0) cv::GaussianBlur(img, img, cv::Size(15, 15), 5);  // smooth scenes too
    EXPECT_EQ(Ldb::full_bits(img), reference_ldb(img)) << "seed " << seed;
  }
  // Other input sizes go through the bilinear resize first.
  cv::Mat big = test::random_image(120, 160, CV_8UC1, 99);
  EXPECT_EQ(Ldb::full_bits(big), reference_ldb(big));
}

TEST(Ldb, DescribePacksTheSelectedBitsLeastSignificantFirst) {
  cv::Mat img = test::random_image(64, 64, CV_8UC1, 7);
  cv::GaussianBlur(img, img, cv::Size(9, 9), 3);
  const auto full = Ldb::full_bits(img);
  for (const auto& sel : {full_ldb_selection(), default_ldb_selection()}) {
    Ldb ldb(sel);
    std::vector<std::uint64_t> code(ldb.words(), ~std::uint64_t{0});
    ldb.describe(img, code.data());
    const auto got = code_bits(code, sel.size());
    for (std::size_t k = 0; k < sel.size(); ++k) ASSERT_EQ(got[k], full[sel.bits[k]]) << k;
    // Unused high bits of the last word are zero.
    if (sel.size() % 64) {
      EXPECT_EQ(code.back() >> (sel.size() % 64), 0u);
    }
  }
}

TEST(Ldb, DefaultSelectionIsEvenlySpacedAndVersioned) {
  const LdbSelection sel = default_ldb_selection();
  ASSERT_EQ(sel.size(), 256u);
  EXPECT_EQ(sel.name, "even256");
  for (std::size_t k = 0; k < 256; ++k) EXPECT_EQ(sel.bits[k], k * 1386 / 256);
  EXPECT_EQ(sel.bits.front(), 0);
  EXPECT_EQ(sel.bits.back(), 1380);
  // The fingerprint is what a map file records: it must never change silently.
  EXPECT_EQ(sel.fingerprint(), default_ldb_selection().fingerprint());
  EXPECT_NE(sel.fingerprint(), full_ldb_selection().fingerprint());
}

TEST(Ldb, BadSelectionsAndImagesAreErrors) {
  EXPECT_THROW(make_ldb_selection("x", {1, 2, 1386}), Error);
  EXPECT_THROW(make_ldb_selection("x", {5, 5}), Error);
  EXPECT_THROW(make_ldb_selection("x", {}), Error);
  Ldb ldb;
  std::vector<std::uint64_t> code(ldb.words());
  EXPECT_THROW(ldb.describe(cv::Mat(), code.data()), Error);
  EXPECT_THROW(ldb.describe(cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(1)), code.data()), Error);
  EXPECT_THROW(ldb.describe(cv::Mat(64, 64, CV_32FC1, cv::Scalar(1)), code.data()), Error);
}

TEST(Ldb, LearningPicksUncorrelatedBalancedBits) {
  // Bits 0..9 independent coin flips; bits 10..19 exact copies of 0..9; bits 20..29
  // their complements; every other bit constant 0. A good selection of 10 bits takes one
  // bit of each family and no constant bit.
  const std::size_t n = 400;
  DescriptorMatrix codes = DescriptorMatrix::binary(n, kLdbFullBits);
  std::mt19937_64 rng(3);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t b = 0; b < 10; ++b) {
      const bool v = rng() & 1u;
      codes.set_bit(i, b, v);
      codes.set_bit(i, 10 + b, v);
      codes.set_bit(i, 20 + b, !v);
    }
  const LdbSelection sel = learn_ldb_selection(codes, 10);
  ASSERT_EQ(sel.size(), 10u);
  std::vector<int> family(10, 0);
  for (auto b : sel.bits) {
    ASSERT_LT(b, 30) << "picked a constant bit";
    family[b % 10]++;
  }
  for (int f = 0; f < 10; ++f) EXPECT_EQ(family[f], 1) << "family " << f;
  EXPECT_EQ(sel.name.rfind("learned:", 0), 0u);
  // Deterministic, and a request larger than the informative bits still completes.
  EXPECT_EQ(learn_ldb_selection(codes, 10), sel);
  EXPECT_EQ(learn_ldb_selection(codes, 40).size(), 40u);
  EXPECT_THROW(learn_ldb_selection(codes.copy_rows(0, 1), 10), Error);
  EXPECT_THROW(learn_ldb_selection(DescriptorMatrix::binary(5, 256), 10), Error);
}

}  // namespace
}  // namespace seqloc
