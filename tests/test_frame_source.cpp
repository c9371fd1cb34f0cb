// io/frame_source: the one frame source of build-map (maps/build.cpp) and localize (engine's
// query streams). A folder and a video built into a map through it give the descriptors the
// Describer computes on each file or decoded frame directly (as build-map computed them
// before it read through the frame source), with the same skipped frames, messages,
// progress and timestamps; batches give the frames next() gives; build-map and localize
// agree on what is a video.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "engine/query_stream.hpp"
#include "io/error.hpp"
#include "io/frame_source.hpp"
#include "io/image_file.hpp"
#include "io/image_list.hpp"
#include "maps/build.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::string absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

// frame0.png .. frame{n-1}.png of seeded noise (natural order differs from string order).
std::vector<cv::Mat> write_folder(const std::string& dir, std::size_t n) {
  fs::create_directories(dir);
  std::vector<cv::Mat> images;
  for (std::size_t i = 0; i < n; ++i) {
    images.push_back(test::random_image(48, 64, CV_8UC3, 700 + i));
    cv::imwrite(dir + "/frame" + std::to_string(i) + ".png", images.back());
  }
  return images;
}

// The plain reference: each image described on its own, one row each.
DescriptorMatrix describe_each(const Describer& d, const std::vector<cv::Mat>& images) {
  DescriptorMatrix m = DescriptorMatrix::binary(images.size(), d.dims());
  for (std::size_t i = 0; i < images.size(); ++i) d.describe(images[i], m, i);
  return m;
}

// Every frame of a video as the FFmpeg backend decodes it.
std::vector<cv::Mat> decode_video(const std::string& path) {
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  std::vector<cv::Mat> frames;
  cv::Mat f;
  while (cap.read(f)) frames.push_back(f.clone());
  return frames;
}

bool same_image(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

DriveInput drive(const std::string& name, const std::string& path) {
  DriveInput d;
  d.name = name;
  d.path = path;
  return d;
}

TEST(FrameSource, BatchesGiveTheFramesNextGives) {
  TempDir dir;
  const std::string folder = dir.file("imgs");
  write_folder(folder, 70);  // more than one batch of 64
  std::ofstream(folder + "/frame5.png") << "not a png";
  std::istringstream none;
  const auto one = open_frame_source(folder, none);
  EXPECT_EQ(one->size_hint(), 70u);
  std::vector<QueryFrame> by_next;
  while (true) {
    QueryFrame f;
    try {
      if (!one->next(f)) break;
    } catch (const FrameError& e) {
      EXPECT_EQ(e.index(), f.index);
      f.problem = e.what();
    }
    by_next.push_back(std::move(f));
  }
  ASSERT_EQ(by_next.size(), 70u);
  const std::string bad = folder + "/frame5.png";
  EXPECT_EQ(by_next[5].problem, test::error_message([&] { read_image_file(bad); }));
  EXPECT_EQ(by_next[5].problem.rfind(bad + ": cannot read image", 0), 0u) << by_next[5].problem;
  EXPECT_EQ(by_next[10].name, folder + "/frame10.png");

  const auto batched = open_frame_source(folder, none);
  std::vector<QueryFrame> batch, all;
  std::vector<std::size_t> sizes;
  while (batched->next_batch(batch, 64) > 0) {
    sizes.push_back(batch.size());
    for (auto& f : batch) all.push_back(std::move(f));
  }
  EXPECT_EQ(sizes, (std::vector<std::size_t>{64, 6}));
  ASSERT_EQ(all.size(), by_next.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].index, by_next[i].index);
    EXPECT_EQ(all[i].source_index, i);
    EXPECT_EQ(all[i].name, by_next[i].name);
    EXPECT_EQ(all[i].problem, by_next[i].problem);
    EXPECT_TRUE(same_image(all[i].image, by_next[i].image)) << i;
  }
  EXPECT_TRUE(all[5].image.empty());
}

TEST(FrameSource, BuildMapOfAFolderIsTheDescriberOnEachFile) {
  TempDir dir;
  const std::string folder = dir.file("imgs");
  std::vector<cv::Mat> images = write_folder(folder, 70);
  const std::string bad = folder + "/frame7.png";
  std::ofstream(bad, std::ios::trunc) << "not a png";
  images.erase(images.begin() + 7);
  // What the image decoder says of it, without the name in front.
  const std::string problem =
      test::error_message([&] { read_image_file(bad); }).substr(bad.size() + 2);
  EXPECT_EQ(problem.rfind("cannot read image", 0), 0u) << problem;
  const Describer d{DescriptorConfig{}};
  BuildOptions o;
  o.skip_unreadable = true;
  std::vector<BuildProgress> progress;
  o.progress = [&](const BuildProgress& p) { progress.push_back(p); };
  const Map map = build_map(d, {drive("f", folder)}, o);
  const Sequence& s = map.sequence(0);
  ASSERT_EQ(s.size(), 69u);
  EXPECT_TRUE(same_contents(s.descriptors(), describe_each(d, images)));
  EXPECT_EQ(s.index(7), 8u);
  EXPECT_EQ(s.source(7), absolute(folder + "/frame8.png"));
  ASSERT_EQ(s.skipped().size(), 1u);
  EXPECT_EQ(s.skipped()[0].index, 7u);
  EXPECT_EQ(s.skipped()[0].path, absolute(bad));
  EXPECT_EQ(s.skipped()[0].problem, problem);
  // Progress: every file once (the bad one too), out of the folder's 70.
  ASSERT_EQ(progress.size(), 70u);
  for (std::size_t i = 0; i < progress.size(); ++i) {
    EXPECT_EQ(progress[i].done, i + 1);
    EXPECT_EQ(progress[i].total, 70u);
    EXPECT_EQ(progress[i].drive, "f");
  }
  // Without skipping: the build stops with the list of bad files.
  const std::string msg = test::error_message([&] { build_map(d, {drive("f", folder)}, {}); });
  EXPECT_EQ(msg, "drive 'f': 1 of 70 images could not be described:\n  " + absolute(bad) + ": " +
                     problem);
}

TEST(FrameSource, BuildMapOfAVideoIsTheDescriberOnEachDecodedFrame) {
  if (!cv::videoio_registry::hasBackend(cv::CAP_FFMPEG)) GTEST_SKIP() << "OpenCV without FFmpeg";
  TempDir dir;
  const std::string video = dir.file("drive.avi");
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(64, 48));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 20; ++i) w.write(test::random_image(48, 64, CV_8UC3, 900 + i));
  }
  const std::vector<cv::Mat> decoded = decode_video(video);
  ASSERT_EQ(decoded.size(), 20u);
  std::vector<cv::Mat> kept;
  for (std::size_t i = 0; i < decoded.size(); i += 3) kept.push_back(decoded[i]);
  const Describer d{DescriptorConfig{}};
  DriveInput in = drive("v", video);
  in.video_step = 3;
  BuildOptions o;
  std::vector<BuildProgress> progress;
  o.progress = [&](const BuildProgress& p) { progress.push_back(p); };
  const Map map = build_map(d, {in}, o);
  const Sequence& s = map.sequence(0);
  ASSERT_EQ(s.size(), 7u);
  EXPECT_TRUE(same_contents(s.descriptors(), describe_each(d, kept)));
  for (std::size_t r = 0; r < s.size(); ++r) {
    EXPECT_EQ(s.index(r), 3 * r);
    EXPECT_NEAR(s.timestamp(r), 0.3 * static_cast<double>(r), 1e-12);  // frame / fps
  }
  EXPECT_EQ(s.video(), absolute(video));
  ASSERT_EQ(progress.size(), 7u);
  EXPECT_EQ(progress.back().done, 7u);
  EXPECT_EQ(progress.back().total, 7u);  // ceil(20 / 3) from the header
  // localize reads the same frames from the same source.
  std::istringstream none;
  const auto q = open_query_stream(video, none, 3);
  QueryFrame f;
  for (std::size_t r = 0; r < kept.size(); ++r) {
    ASSERT_TRUE(q->next(f));
    EXPECT_EQ(f.source_index, 3 * r);
    EXPECT_EQ(f.name, video + ":" + std::to_string(3 * r));
    EXPECT_TRUE(same_image(f.image, kept[r])) << r;
  }
  EXPECT_FALSE(q->next(f));
  EXPECT_EQ(q->input_frames(), 20u);
}

// A lossless video of a folder's images is the folder to build-map: the same codes.
TEST(FrameSource, ALosslessVideoOfAFolderGivesTheFoldersCodes) {
  if (!cv::videoio_registry::hasBackend(cv::CAP_FFMPEG)) GTEST_SKIP() << "OpenCV without FFmpeg";
  TempDir dir;
  const std::vector<cv::Mat> images = write_folder(dir.file("imgs"), 12);
  const std::string video = dir.file("drive.avi");
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 10.0,
                      cv::Size(64, 48));
    ASSERT_TRUE(w.isOpened()) << "FFmpeg's FFV1 encoder";
    for (const auto& im : images) w.write(im);
  }
  const std::vector<cv::Mat> decoded = decode_video(video);
  ASSERT_EQ(decoded.size(), images.size());
  for (std::size_t i = 0; i < images.size(); ++i)
    ASSERT_TRUE(same_image(decoded[i], images[i])) << "FFV1 is lossless; frame " << i;
  const Describer d{DescriptorConfig{}};
  const Map map = build_map(d, {drive("folder", dir.file("imgs")), drive("video", video)}, {});
  EXPECT_EQ(map.sequence(0).source_kind(), SourceKind::Images);
  EXPECT_EQ(map.sequence(1).source_kind(), SourceKind::Video);
  EXPECT_TRUE(same_contents(map.sequence(0).descriptors(), map.sequence(1).descriptors()));
  EXPECT_TRUE(same_contents(map.sequence(0).descriptors(), describe_each(d, images)));
}

// build-map and localize took videos by two extension lists, then opened them by two
// openers with two messages: one list, one opener, one message.
TEST(FrameSource, BuildMapAndLocalizeAgreeOnWhatIsAVideo) {
  TempDir dir;
  const Describer d{DescriptorConfig{}};
  for (const char* name : {"clip.wmv", "clip.ogv", "clip.MJPG"}) {
    const std::string p = dir.file(name);
    std::ofstream(p) << "not a video\n";
    EXPECT_TRUE(is_video_file(p)) << name;
    EXPECT_EQ(drive_input_kind(p), "video") << name;
    const std::string expected = p + ": cannot open video (unsupported or corrupt)";
    std::istringstream none;
    EXPECT_EQ(test::error_message([&] { open_frame_source(p, none); }), expected);
    EXPECT_EQ(test::error_message([&] { open_query_stream(p, none); }), expected);
    EXPECT_EQ(test::error_message([&] { build_map(d, {drive("v", p)}, {}); }),
              "drive 'v': " + expected);
  }
}

TEST(FrameSource, RefusesWhatIsNotFrames) {
  TempDir dir;
  std::istringstream none;
  const std::string npy = dir.file("d.npy");
  std::ofstream(npy) << "x";
  EXPECT_EQ(test::error_message([&] { open_frame_source(npy, none); }),
            npy + ": a descriptor file (.npy), not images or a video");
  EXPECT_EQ(test::error_message([&] { open_frame_source(dir.file("missing"), none); }),
            dir.file("missing") + ": no such folder or file");
  EXPECT_EQ(test::error_message([&] { open_frame_source("camera:x", none); }),
            "camera:x: expected camera:N with N a device number");
}

}  // namespace
}  // namespace seqloc
