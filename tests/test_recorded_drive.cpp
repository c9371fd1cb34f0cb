// Recorded drives without ROS: a bag path with no reader registered is refused saying
// why; a registered reader's frames build the map that the same images as files build (same
// codes), with its stamps, positions and grouping; a frame that does not decode is listed or
// skipped; the query side (open_query_stream, read_query_drive) reads the same frames.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "engine/query_stream.hpp"
#include "maps/build.hpp"
#include "maps/recorded_drive.hpp"
#include "test_util.hpp"

namespace seqloc::test {
namespace {

// A recording of `images` in memory: frame k stamped 10 + k, at x = 3k metres; frame `bad`
// (if any) does not decode.
class MemoryDrive : public RecordedDrive {
 public:
  MemoryDrive(std::vector<cv::Mat> images, std::size_t every, std::size_t bad)
      : images_(std::move(images)), every_(every), bad_(bad) {}
  bool next(RecordedFrame& f) override {
    while (k_ < images_.size() && k_ % every_ != 0) ++k_;
    if (k_ >= images_.size()) return false;
    f = RecordedFrame{};
    f.index = k_;
    f.timestamp = 10.0 + static_cast<double>(k_);
    f.position = {3.0 * static_cast<double>(k_), 1.0};
    f.name = "mem:/cam#" + std::to_string(k_);
    if (k_ == bad_)
      f.problem = "cannot decode the image";
    else
      f.image = images_[k_].clone();
    ++k_;
    return true;
  }
  std::size_t input_frames() const override { return images_.size(); }
  std::string source() const override { return "mem.rec:/cam"; }
  PositionKind position_kind() const override { return PositionKind::Metric; }

 private:
  std::vector<cv::Mat> images_;
  std::size_t every_, bad_, k_ = 0;
};

class RecordedDrives : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int k = 0; k < 12; ++k) {
      images_.push_back(random_image(32, 64, CV_8UC3, 100 + static_cast<std::uint64_t>(k)));
      const std::string p = tmp_.file("frame" + std::to_string(k) + ".png");
      cv::imwrite(p, images_.back());
      paths_.push_back(p);
    }
    register_recorded_drive_reader(
        {"memory",
         [](const std::string& p) {
           return p.rfind(".rec:", std::string::npos) != std::string::npos;
         },
         // (the images by value: the registry outlives this fixture)
         [imgs = images_](const std::string& p,
                          const RecordedDriveOptions& o) -> std::unique_ptr<RecordedDrive> {
           return std::make_unique<MemoryDrive>(imgs, o.every,
                                                p.find("bad") != std::string::npos ? 5 : 99);
         }});
  }
  TempDir tmp_;
  std::vector<cv::Mat> images_;
  std::vector<std::string> paths_;
};

std::string codes(const DescriptorMatrix& m) {
  std::string s;
  for (std::size_t r = 0; r < m.rows(); ++r)
    s.append(reinterpret_cast<const char*>(m.code(r)), m.row_bytes());
  return s;
}

TEST(RecordedDriveRegistry, ABagWithoutAReaderSaysSeqlocWasBuiltWithoutRos) {
  const std::string msg =
      error_message([] { drive_input_kind("/data/summer.bag:/camera/image_raw"); });
  EXPECT_NE(msg.find("summer.bag:/camera/image_raw"), std::string::npos) << msg;
  EXPECT_NE(msg.find("built without ROS"), std::string::npos) << msg;
  std::istringstream in;
  EXPECT_NE(error_message([&] { open_query_stream("x.bag", in); }).find("built without ROS"),
            std::string::npos);
}

TEST_F(RecordedDrives, ARecordingBuildsTheMapItsImagesBuildAsFiles) {
  const Describer d{DescriptorConfig{}};
  DriveInput rec;
  rec.name = "r";
  rec.path = "mem.rec:/cam";
  DriveInput files;
  files.name = "f";
  files.path = tmp_.path().string();
  const Map a = build_map(d, {rec}, {});
  const Map b = build_map(d, {files}, {});
  ASSERT_EQ(a.sequence(0).size(), 12u);
  EXPECT_EQ(codes(a.sequence(0).descriptors()), codes(b.sequence(0).descriptors()));
  EXPECT_EQ(a.sequence(0).source_kind(), SourceKind::Video);
  EXPECT_EQ(a.sequence(0).video(), "mem.rec:/cam");
  EXPECT_EQ(a.position_frame().kind, PositionKind::Metric);
  for (std::size_t k = 0; k < 12; ++k) {
    EXPECT_EQ(a.sequence(0).index(k), k);
    EXPECT_EQ(a.sequence(0).timestamp(k), 10.0 + static_cast<double>(k));
    EXPECT_EQ(a.sequence(0).position(k).x, 3.0 * static_cast<double>(k));
  }
  // --every reaches the reader; grouping takes each group's first frame's stamp and position.
  rec.video_step = 2;
  DescriptorConfig g;
  g.group = 2;
  const Map c = build_map(Describer(g), {rec}, {});
  ASSERT_EQ(c.sequence(0).size(), 3u);  // frames 0 2 | 4 6 | 8 10
  EXPECT_EQ(c.sequence(0).index(1), 4u);
  EXPECT_EQ(c.sequence(0).timestamp(2), 18.0);
  EXPECT_EQ(c.sequence(0).position(1).x, 12.0);
}

TEST_F(RecordedDrives, AFrameThatDoesNotDecodeIsListedOrSkipped) {
  const Describer d{DescriptorConfig{}};
  DriveInput rec;
  rec.name = "r";
  rec.path = "bad.rec:/cam";
  const std::string msg = error_message([&] { build_map(d, {rec}, {}); });
  EXPECT_NE(msg.find("mem:/cam#5: cannot decode the image"), std::string::npos) << msg;
  BuildOptions skip;
  skip.skip_unreadable = true;
  const Map m = build_map(d, {rec}, skip);
  ASSERT_EQ(m.sequence(0).size(), 11u);
  EXPECT_EQ(m.sequence(0).index(5), 6u);
  ASSERT_EQ(m.sequence(0).skipped().size(), 1u);
  EXPECT_EQ(m.sequence(0).skipped()[0].index, 5u);
  // Bag options on a drive that is no recording are refused.
  DriveInput files;
  files.name = "f";
  files.path = tmp_.path().string();
  files.poses_topic = "/gps";
  EXPECT_NE(error_message([&] { build_map(d, {files}, {}); }).find("for recorded drives"),
            std::string::npos);
}

TEST_F(RecordedDrives, QueryStreamsReadTheRecordingsFrames) {
  std::istringstream in;
  auto read_all = [&](const std::string& spec, std::size_t every) {
    auto s = open_query_stream(spec, in, every);
    QueryFrame f;
    std::vector<std::string> names;
    while (true) {
      try {
        if (!s->next(f)) break;
        EXPECT_FALSE(f.image.empty());
        names.push_back(f.name);
      } catch (const FrameError& e) {
        names.push_back(std::string("error ") + e.what());
      }
    }
    return names;
  };
  EXPECT_EQ(read_all("mem.rec:/cam", 3),
            (std::vector<std::string>{"mem:/cam#0", "mem:/cam#3", "mem:/cam#6", "mem:/cam#9"}));
  const std::vector<std::string> bad = read_all("bad.rec:/cam", 1);
  ASSERT_EQ(bad.size(), 12u);  // the stream goes on after the frame that does not decode
  EXPECT_EQ(bad[5], "error mem:/cam#5: cannot decode the image");
  EXPECT_EQ(bad[6], "mem:/cam#6");
  std::vector<std::string> images;
  const DescriptorMatrix q = read_query_drive("mem.rec:/cam", DescriptorConfig{}, &images);
  const DescriptorMatrix files = read_query_drive(tmp_.path().string(), DescriptorConfig{});
  EXPECT_EQ(codes(q), codes(files));
  ASSERT_EQ(images.size(), 12u);
  EXPECT_EQ(images[4], "mem:/cam#4");
}

// The codes of every frame a stream gives, described one by one.
std::string stream_codes(FrameSource& s, std::vector<std::size_t>* source_indices = nullptr) {
  const Describer d{DescriptorConfig{}};
  std::string out;
  QueryFrame f;
  while (s.next(f)) {
    out += codes(d.describe(f.image));
    if (source_indices) source_indices->push_back(f.source_index);
  }
  return out;
}

// open_sequence_frames (FAB-MAP's map images): the frames a map was built from, by its
// frame numbers, from image files, a video or a recording; their codes are the map's.
TEST_F(RecordedDrives, ASequencesFramesAreTheImagesItWasBuiltFrom) {
  const Describer d{DescriptorConfig{}};
  DriveInput rec;
  rec.name = "r";
  rec.path = "mem.rec:/cam";
  rec.video_step = 3;
  DriveInput files;
  files.name = "f";
  files.path = tmp_.path().string();
  const std::string video = tmp_.file("drive.avi");
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(64, 32));
    ASSERT_TRUE(w.isOpened());
    for (const cv::Mat& img : images_) w.write(img);
  }
  DriveInput vid;
  vid.name = "v";
  vid.path = video;
  vid.video_step = 2;
  const Map m = build_map(d, {rec, files, vid}, {});
  for (std::size_t t = 0; t < 3; ++t) {
    const Sequence& s = m.sequence(t);
    std::vector<std::size_t> got;
    const auto frames = open_sequence_frames(s);
    EXPECT_EQ(stream_codes(*frames, &got), codes(s.descriptors())) << s.name();
    ASSERT_EQ(got.size(), s.size()) << s.name();
    for (std::size_t r = 0; r < s.size(); ++r) EXPECT_EQ(got[r], s.index(r)) << s.name();
  }
  EXPECT_EQ(m.sequence(0).index(2), 6u);  // frames 0 3 6 9
  EXPECT_EQ(m.sequence(2).index(2), 4u);  // frames 0 2 4 ...
  // A map built past a frame that did not decode reads the frames after it.
  rec.path = "bad.rec:/cam";
  rec.video_step = 1;
  BuildOptions skip;
  skip.skip_unreadable = true;
  const Map b = build_map(d, {rec}, skip);
  ASSERT_EQ(b.sequence(0).index(5), 6u);
  EXPECT_EQ(stream_codes(*open_sequence_frames(b.sequence(0))), codes(b.sequence(0).descriptors()));
  // A video and an image list as query drives: read_query_drive gives the codes of the frames
  // open_query_stream gives (a video query is described as a video map is).
  std::istringstream in;
  EXPECT_EQ(codes(read_query_drive(video, DescriptorConfig{})),
            stream_codes(*open_query_stream(video, in)));
  std::vector<std::string> names;
  read_query_drive(video, DescriptorConfig{}, &names);
  ASSERT_EQ(names.size(), 12u);
  EXPECT_EQ(names[3], video + ":3");
  RecordedDriveOptions every2;
  every2.every = 2;
  read_query_drive(video, DescriptorConfig{}, &names, every2);
  ASSERT_EQ(names.size(), 6u);
  EXPECT_EQ(names[1], video + ":2");
  // ... options a folder would ignore are refused.
  const std::string folder = error_message(
      [&] { read_query_drive(tmp_.path().string(), DescriptorConfig{}, nullptr, every2); });
  EXPECT_NE(folder.find("--every for a bag or a video"), std::string::npos) << folder;
  RecordedDriveOptions poses;
  poses.poses_topic = "/gps";
  EXPECT_NE(error_message([&] {
              read_query_drive(video, DescriptorConfig{}, nullptr, poses);
            }).find("--poses-topic and --min-distance are for recorded drives"),
            std::string::npos);
  DriveInput all = vid;
  all.video_step = 1;
  EXPECT_EQ(codes(read_query_drive(video, DescriptorConfig{})),
            codes(build_map(d, {all}, {}).sequence(0).descriptors()));
  // A sequence of descriptors only has no images; a video that is gone is named.
  SequenceParts p;
  p.name = "npy";
  p.descriptors = random_codes(3, 256, 1);
  const Sequence only(std::move(p));
  const std::string msg = error_message([&] { open_sequence_frames(only); });
  EXPECT_NE(msg.find("map sequence npy"), std::string::npos) << msg;
  EXPECT_NE(msg.find("descriptors only"), std::string::npos) << msg;
  std::filesystem::remove(video);
  const std::string gone = error_message([&] { open_sequence_frames(m.sequence(2)); });
  EXPECT_NE(gone.find("map sequence v"), std::string::npos) << gone;
  EXPECT_NE(gone.find("drive.avi"), std::string::npos) << gone;
}

}  // namespace
}  // namespace seqloc::test
