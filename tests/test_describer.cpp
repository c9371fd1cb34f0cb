// The describer: channel stacking, the thumbnail vector, frame grouping, describing
// image files on all cores with bad-file reporting, descriptor identity.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "features/describer.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

cv::Mat scene(int seed) {
  cv::Mat img = test::random_image(60, 80, CV_8UC3, static_cast<std::uint64_t>(seed));
  cv::GaussianBlur(img, img, cv::Size(7, 7), 2);
  return img;
}

TEST(Describer, StackedLdbIsTheConcatenationOfPerChannelCodes) {
  DescriptorConfig cfg;
  cfg.channels = {ChannelSpec::grey(), ChannelSpec::invariant(0.48)};
  Describer d(cfg);
  EXPECT_EQ(d.dims(), 512u);
  EXPECT_EQ(d.kind(), DescriptorKind::Binary);
  const cv::Mat img = scene(1);
  const DescriptorMatrix code = d.describe(img);
  Ldb ldb;
  std::vector<std::uint64_t> grey(4), ii(4);
  ldb.describe(to_grey8(img), grey.data());
  ldb.describe(illumination_invariant(img, 0.48), ii.data());
  for (int w = 0; w < 4; ++w) {
    EXPECT_EQ(code.code(0)[w], grey[w]);
    EXPECT_EQ(code.code(0)[4 + w], ii[w]);
  }
}

TEST(Describer, StackingWorksAtAnyBitOffset) {
  DescriptorMatrix a = DescriptorMatrix::binary(2, 10), b = DescriptorMatrix::binary(2, 70);
  a.set_bit(0, 9, true);
  b.set_bit(0, 0, true);
  b.set_bit(0, 69, true);
  b.set_bit(1, 33, true);
  const DescriptorMatrix s = stack_descriptors({&a, &b});
  ASSERT_EQ(s.dims(), 80u);
  for (std::size_t k = 0; k < 80; ++k) {
    const bool want0 = k == 9 || k == 10 || k == 79;
    EXPECT_EQ(s.bit(0, k), want0) << k;
    EXPECT_EQ(s.bit(1, k), k == 43) << k;
  }
  DescriptorMatrix f = DescriptorMatrix::floats(2, 3);
  EXPECT_THROW(stack_descriptors({&a, &f}), Error);
  DescriptorMatrix c = DescriptorMatrix::binary(3, 8);
  EXPECT_THROW(stack_descriptors({&a, &c}), Error);
}

TEST(Describer, ThumbnailIsThePatchNormalisedSeqSlamImage) {
  DescriptorConfig cfg;
  cfg.method = "thumbnail";
  cfg.thumbnail.unit_norm = false;
  Describer raw(cfg);
  cfg.thumbnail.unit_norm = true;
  Describer unit(cfg);
  ASSERT_EQ(raw.dims(), 64u * 32u);
  EXPECT_EQ(raw.kind(), DescriptorKind::Float);
  const cv::Mat img = scene(2);
  cv::Mat small;
  cv::resize(to_grey8(img), small, cv::Size(64, 32), 0, 0, cv::INTER_LINEAR);
  const cv::Mat expected = patch_normalise(small, 8);
  const DescriptorMatrix v = raw.describe(img);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 64; ++x) ASSERT_FLOAT_EQ(v.vec(0)[y * 64 + x], expected.at<float>(y, x));
  const DescriptorMatrix u = unit.describe(img);
  double ss = 0, dot = 0;
  for (std::size_t k = 0; k < u.dims(); ++k) {
    ss += u.vec(0)[k] * u.vec(0)[k];
    dot += u.vec(0)[k] * v.vec(0)[k];
  }
  EXPECT_NEAR(ss, 1.0, 1e-5);
  EXPECT_GT(dot, 0);
  EXPECT_NE(raw.spec(), unit.spec());
}

TEST(Describer, GroupingTakesTheMajorityAndTheFirstFrameOnTies) {
  // Three frames: bit 0 set in 2 of 3, bit 1 in 1 of 3, bit 2 in all.
  DescriptorMatrix m = DescriptorMatrix::binary(5, 3);
  m.set_bit(0, 0, true);
  m.set_bit(1, 0, true);
  m.set_bit(2, 1, true);
  for (int r = 0; r < 3; ++r) m.set_bit(r, 2, true);
  // Last group: frames 3 and 4 disagree on bit 0 (tie -> frame 3's bit), agree on bit 1.
  m.set_bit(3, 0, true);
  m.set_bit(3, 1, true);
  m.set_bit(4, 1, true);
  const DescriptorMatrix g = group_frames(m, 3);
  ASSERT_EQ(g.rows(), 2u);
  EXPECT_TRUE(g.bit(0, 0));
  EXPECT_FALSE(g.bit(0, 1));
  EXPECT_TRUE(g.bit(0, 2));
  EXPECT_TRUE(g.bit(1, 0));
  EXPECT_TRUE(g.bit(1, 1));
  EXPECT_FALSE(g.bit(1, 2));
  EXPECT_THROW(group_frames(m, 0), Error);
}

TEST(Describer, GroupingFloatsAveragesAndRenormalises) {
  DescriptorMatrix m = DescriptorMatrix::floats(3, 2);
  m.mutable_vec(0)[0] = 1;
  m.mutable_vec(1)[1] = 1;
  m.mutable_vec(2)[0] = 4;
  const DescriptorMatrix plain = group_frames(m, 2, false);
  EXPECT_FLOAT_EQ(plain.vec(0)[0], 0.5f);
  EXPECT_FLOAT_EQ(plain.vec(0)[1], 0.5f);
  EXPECT_FLOAT_EQ(plain.vec(1)[0], 4.0f);
  const DescriptorMatrix unit = group_frames(m, 2, true);
  EXPECT_FLOAT_EQ(unit.vec(0)[0], static_cast<float>(1 / std::sqrt(2.0)));
  EXPECT_FLOAT_EQ(unit.vec(1)[0], 1.0f);
}

TEST(Describer, DescribesFilesInParallelExactlyAsInMemory) {
  test::TempDir dir;
  std::vector<std::string> paths;
  for (int i = 0; i < 24; ++i) {
    paths.push_back(dir.file("img" + std::to_string(i) + ".png"));
    ASSERT_TRUE(cv::imwrite(paths.back(), scene(i)));
  }
  Describer d{DescriptorConfig{}};
  std::size_t last = 0;
  DescribeOptions opt;
  opt.progress = [&](std::size_t done, std::size_t total) {
    EXPECT_EQ(total, paths.size());
    last = std::max(last, done);
  };
  const DescribedImages got = describe_images(d, paths, opt);
  EXPECT_EQ(last, paths.size());
  ASSERT_EQ(got.descriptors.rows(), paths.size());
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const DescriptorMatrix one = d.describe(cv::imread(paths[i], cv::IMREAD_UNCHANGED));
    for (std::size_t w = 0; w < 4; ++w) EXPECT_EQ(got.descriptors.code(i)[w], one.code(0)[w]);
  }
  // Same inputs, same outputs.
  EXPECT_TRUE(same_contents(describe_images(d, paths).descriptors, got.descriptors));
}

TEST(Describer, UnreadableImagesAreListedOrSkippedWhenAsked) {
  test::TempDir dir;
  std::vector<std::string> paths;
  for (int i = 0; i < 4; ++i) {
    paths.push_back(dir.file("f" + std::to_string(i) + ".png"));
    ASSERT_TRUE(cv::imwrite(paths.back(), scene(i)));
  }
  {
    std::ofstream corrupt(paths[1], std::ios::binary | std::ios::trunc);
    corrupt << "\x89PNG\r\n\x1a\n this is not a png body";
  }
  paths.push_back(dir.file("missing.png"));
  Describer d{DescriptorConfig{}};
  try {
    describe_images(d, paths);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("2 of 5"), std::string::npos) << msg;
    EXPECT_NE(msg.find("f1.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("missing.png"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("f0.png"), std::string::npos) << msg;
  }
  DescribeOptions skip;
  skip.skip_unreadable = true;
  const DescribedImages got = describe_images(d, paths, skip);
  EXPECT_EQ(got.descriptors.rows(), 3u);
  EXPECT_EQ(got.kept, (std::vector<std::size_t>{0, 2, 3}));
  ASSERT_EQ(got.skipped.size(), 2u);
  EXPECT_EQ(got.skipped[0].index, 1u);
  EXPECT_EQ(got.skipped[1].path, paths[4]);
  EXPECT_THROW(describe_images(d, {}), Error);
}

TEST(Describer, SpecsNameWhatDiffers) {
  DescriptorConfig a;
  DescriptorConfig b;
  b.ldb_selection = full_ldb_selection();
  const DescriptorSpec sa = Describer(a).spec(), sb = Describer(b).spec();
  EXPECT_EQ(sa, Describer(a).spec());
  const std::string why = sa.mismatch(sb);
  EXPECT_NE(why.find("dims"), std::string::npos) << why;
  DescriptorConfig c;
  c.channels = {ChannelSpec::green()};
  EXPECT_NE(sa.mismatch(Describer(c).spec()).find("channels"), std::string::npos);
  EXPECT_NE(sa.summary().find("even256"), std::string::npos);
  DescriptorConfig bad;
  bad.method = "surf";
  EXPECT_THROW(Describer{bad}, Error);
}

}  // namespace
}  // namespace seqloc
