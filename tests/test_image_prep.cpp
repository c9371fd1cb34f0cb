// Image preparation: grey conversion, illumination-invariant and colour-constant
// channels, SeqSLAM patch normalisation.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "features/image_prep.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

TEST(ImagePrep, AlphaFromWavelengthsSatisfiesEquationTwo) {
  const double lr = 600, lg = 530, lb = 460;
  const double a = invariant_alpha_from_wavelengths(lr, lg, lb);
  EXPECT_NEAR(1.0 / lg, a / lb + (1.0 - a) / lr, 1e-12);
  EXPECT_GT(a, 0.0);
  EXPECT_LT(a, 1.0);
  EXPECT_THROW(invariant_alpha_from_wavelengths(500, 500, 500), Error);
  EXPECT_THROW(invariant_alpha_from_wavelengths(-1, 500, 400), Error);
}

TEST(ImagePrep, InvariantImageIgnoresAGlobalIntensityScale) {
  // A colourful scene, and the same scene with half the light on every channel.
  cv::Mat scene = test::random_image(48, 64, CV_8UC3, 5);
  scene = scene / 2 + cv::Scalar(100, 100, 100);  // values 100..227
  cv::Mat dim;
  scene.convertTo(dim, CV_8UC3, 0.5);
  const cv::Mat a = illumination_invariant(scene, 0.48);
  const cv::Mat b = illumination_invariant(dim, 0.48);
  ASSERT_EQ(a.type(), CV_8UC1);
  // Grey images differ by about 80 levels; the invariant ones only by 8-bit rounding.
  cv::Mat ga = to_grey8(scene), gb = to_grey8(dim);
  EXPECT_GT(cv::mean(cv::abs(ga - gb))[0], 50.0);
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  EXPECT_LT(cv::mean(diff)[0], 1.5);
  double maxdiff = 0;
  cv::minMaxLoc(diff, nullptr, &maxdiff);
  EXPECT_LE(maxdiff, 4.0);
  // Yet the image carries the scene's chromaticity: it is not flat.
  cv::Scalar mean, sd;
  cv::meanStdDev(a, mean, sd);
  EXPECT_GT(sd[0], 3.0);
}

TEST(ImagePrep, InvariantImageHandlesBlackPixelsWithoutWrapAround) {
  cv::Mat black(8, 8, CV_8UC3, cv::Scalar(0, 0, 0));
  // Weights sum to zero: log((0+1)/256) cancels, the value is the mid level 128.
  const cv::Mat ii = illumination_invariant(black, 0.48);
  EXPECT_EQ(cv::countNonZero(ii != 128), 0);
  // A pure green pixel maps high, a pure blue/red one low: monotone, clamped, no wrap.
  cv::Mat px(1, 3, CV_8UC3);
  px.at<cv::Vec3b>(0, 0) = {0, 255, 0};
  px.at<cv::Vec3b>(0, 1) = {255, 0, 255};
  px.at<cv::Vec3b>(0, 2) = {128, 128, 128};
  const cv::Mat v = illumination_invariant(px, 0.5);
  EXPECT_EQ(v.at<unsigned char>(0, 0), 255);
  EXPECT_EQ(v.at<unsigned char>(0, 1), 0);
  EXPECT_EQ(v.at<unsigned char>(0, 2), 128);
}

TEST(ImagePrep, LogChannelIsTheWeightedLogSum) {
  cv::Mat px(1, 1, CV_8UC3);
  px.at<cv::Vec3b>(0, 0) = {63, 127, 31};  // B, G, R
  const ChannelSpec spec = ChannelSpec::log_weights(-0.3, 1.0, -0.5, 20.0);
  const double f = -0.3 * std::log(32 / 256.0) + std::log(128 / 256.0) - 0.5 * std::log(64 / 256.0);
  const int expected = static_cast<int>(std::lround(128 + 20.0 * f));
  EXPECT_EQ(make_channel(px, spec).at<unsigned char>(0, 0), expected);
}

TEST(ImagePrep, ChannelNamesParseAndRoundTrip) {
  EXPECT_EQ(parse_channel("grey").type, ChannelSpec::Type::Grey);
  EXPECT_EQ(parse_channel("gray").type, ChannelSpec::Type::Grey);
  EXPECT_EQ(parse_channel("green").type, ChannelSpec::Type::Green);
  const ChannelSpec ii = parse_channel("ii:0.48");
  EXPECT_DOUBLE_EQ(ii.w_g, 1.0);
  EXPECT_DOUBLE_EQ(ii.w_b, -0.48);
  EXPECT_DOUBLE_EQ(ii.w_r, -0.52);
  const ChannelSpec wl = parse_channel("ii:wl=600,530,460");
  EXPECT_NEAR(wl.w_b, -invariant_alpha_from_wavelengths(600, 530, 460), 1e-12);
  const ChannelSpec lg = parse_channel("log:0.5,1,-1.5@32");
  EXPECT_DOUBLE_EQ(lg.gain, 32.0);
  for (const auto& s : {ii, wl, lg, ChannelSpec::grey(), ChannelSpec::green()})
    EXPECT_EQ(parse_channel(s.name()), s) << s.name();
  EXPECT_THROW(parse_channel("infrared"), Error);
  EXPECT_THROW(parse_channel("ii:abc"), Error);
  EXPECT_THROW(parse_channel("ii:1.5"), Error);
  EXPECT_THROW(parse_channel("log:1,2"), Error);
  EXPECT_THROW(parse_channel("ii:wl=1,2"), Error);
}

TEST(ImagePrep, LogChannelsRefuseGreyInput) {
  cv::Mat grey(8, 8, CV_8UC1, cv::Scalar(50));
  EXPECT_THROW(make_channel(grey, ChannelSpec::invariant(0.48)), Error);
  EXPECT_NO_THROW(make_channel(grey, ChannelSpec::green()));
}

TEST(ImagePrep, GreyConversionAcceptsCommonFormats) {
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(10, 20, 30));
  EXPECT_EQ(to_grey8(bgr).type(), CV_8UC1);
  cv::Mat bgra(4, 4, CV_8UC4, cv::Scalar(10, 20, 30, 255));
  EXPECT_EQ(cv::norm(to_grey8(bgra), to_grey8(bgr), cv::NORM_INF), 0.0);
  cv::Mat deep(4, 4, CV_16UC1, cv::Scalar(257 * 77));
  EXPECT_EQ(to_grey8(deep).at<unsigned char>(0, 0), 77);
  EXPECT_THROW(to_grey8(cv::Mat()), Error);
  EXPECT_THROW(to_grey8(cv::Mat(4, 4, CV_32FC1)), Error);
}

TEST(ImagePrep, PatchNormalisationGivesZeroMeanUnitSpreadPerBlock) {
  cv::Mat img = test::random_image(32, 64, CV_8UC1, 11);
  img(cv::Rect(0, 0, 8, 8)).setTo(42);  // one flat block
  const cv::Mat n = patch_normalise(img, 8);
  ASSERT_EQ(n.type(), CV_32FC1);
  for (int y = 0; y < 32; y += 8)
    for (int x = 0; x < 64; x += 8) {
      cv::Scalar mean, sd;
      cv::meanStdDev(n(cv::Rect(x, y, 8, 8)), mean, sd);
      EXPECT_NEAR(mean[0], 0.0, 1e-4);
      if (x == 0 && y == 0)
        EXPECT_EQ(sd[0], 0.0);
      else
        EXPECT_NEAR(sd[0], 1.0, 1e-4);
    }
  EXPECT_THROW(patch_normalise(img, 0), Error);
}

}  // namespace
}  // namespace seqloc
