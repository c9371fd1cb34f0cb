// The one image decoder (io/image_file): the formats it takes, by their bytes; the
// ones it refuses; every refusal a seqloc::Error naming the file.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "io/error.hpp"
#include "io/image_file.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

cv::Mat test_image(int type) {
  cv::Mat img(24, 40, type);
  cv::randu(img, 0, 255);
  return img;
}

std::vector<std::uint8_t> encoded(const std::string& ext, const cv::Mat& img) {
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(ext, img, bytes)) << ext;
  return bytes;
}

void write_bytes(const std::string& path, const std::vector<std::uint8_t>& b) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()),
                                              static_cast<std::streamsize>(b.size()));
}

TEST(ImageFile, DecodesTheDatasetFormatsExactlyAsOpenCvReadsThem) {
  test::TempDir dir;
  const cv::Mat colour = test_image(CV_8UC3), grey = test_image(CV_8UC1);
  for (const auto& [ext, format, img] :
       std::vector<std::tuple<std::string, std::string, cv::Mat>>{{".png", "png", colour},
                                                                  {".jpg", "jpeg", colour},
                                                                  {".bmp", "bmp", colour},
                                                                  {".pgm", "pnm", grey},
                                                                  {".ppm", "pnm", colour},
                                                                  {".tiff", "tiff", colour},
                                                                  {".webp", "webp", colour}}) {
    const auto bytes = encoded(ext, img);
    EXPECT_EQ(image_format(bytes.data(), bytes.size()), format) << ext;
    // Saved under a name without the extension: the format comes from the bytes.
    const std::string f = dir.file("frame" + ext + ".data");
    write_bytes(f, bytes);
    const cv::Mat got = read_image_file(f);
    const cv::Mat want = cv::imread(f, cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(want.empty()) << ext;
    ASSERT_EQ(got.type(), want.type()) << ext;
    ASSERT_EQ(got.size(), want.size()) << ext;
    EXPECT_EQ(cv::norm(got, want, cv::NORM_INF), 0.0) << ext;
  }
}

TEST(ImageFile, RefusesTheFormatsWhoseDecodersFuzzingBroke) {
  test::TempDir dir;
  const cv::Mat colour = test_image(CV_8UC3);
  cv::Mat floats;
  colour.convertTo(floats, CV_32F, 1.0 / 255);
  for (const auto& [ext, img] : std::vector<std::pair<std::string, cv::Mat>>{
           {".jp2", colour}, {".exr", floats}, {".hdr", floats}, {".pfm", floats}, {".ras", colour}}) {
    std::vector<std::uint8_t> bytes;
    try {
      if (!cv::imencode(ext, img, bytes)) continue;
    } catch (const cv::Exception&) {
      continue;  // this OpenCV has no encoder for it
    }
    EXPECT_EQ(image_format(bytes.data(), bytes.size()), "") << ext;
    const std::string f = dir.file("frame" + ext);
    write_bytes(f, bytes);
    const std::string msg = test::error_message([&] { read_image_file(f); });
    EXPECT_EQ(msg, f + ": cannot read image (its bytes are not PNG, JPEG, BMP, PNM, TIFF or WebP: "
                       "corrupt, or a format seqloc does not read)");
  }
}

TEST(ImageFile, TheOpenExrHeaderThatAskedForGigabytesIsRefused) {
  // fuzz_image's finding: 2.7 kB of mutated OpenEXR that made OpenEXR allocate over 1 GB.
  const std::string f =
      std::string(SEQLOC_SOURCE_DIR) + "/tests/fuzz_regressions/image/openexr-huge-attribute.exr";
  std::ifstream in(f, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  const std::string msg = test::error_message([&] { decode_image("q.exr", bytes.data(), bytes.size()); });
  EXPECT_EQ(msg.rfind("q.exr: cannot read image (its bytes are not PNG", 0), 0u) << msg;
}

TEST(ImageFile, CorruptTruncatedEmptyMissingAndSpecialFilesNameTheFile) {
  test::TempDir dir;
  auto png = encoded(".png", test_image(CV_8UC3));
  png.resize(png.size() / 2);
  const std::string cut = dir.file("cut.png"), empty = dir.file("empty.png"),
                    text = dir.file("text.png"), fifo = dir.file("fifo.png");
  write_bytes(cut, png);
  std::ofstream(empty).close();
  std::ofstream(text) << "not an image\n";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_EQ(test::error_message([&] { read_image_file(cut); }),
            cut + ": cannot read image (corrupt or truncated)");
  EXPECT_EQ(test::error_message([&] { read_image_file(empty); }),
            empty + ": cannot read image (empty file)");
  EXPECT_EQ(test::error_message([&] { read_image_file(text); }).rfind(text + ": cannot read image (its bytes", 0), 0u);
  EXPECT_EQ(test::error_message([&] { read_image_file(dir.file("none.png")); }),
            dir.file("none.png") + ": no such file");
  EXPECT_NE(test::error_message([&] { read_image_file(fifo); }).find(fifo + ": not a regular file"),
            std::string::npos);
  EXPECT_NE(test::error_message([&] { read_image_file(dir.path().string()); }).find("is a folder"),
            std::string::npos);
  // Too short to tell.
  const std::uint8_t two[] = {0xff, 0xd8};
  EXPECT_EQ(image_format(two, 2), "");
}

}  // namespace
}  // namespace seqloc
