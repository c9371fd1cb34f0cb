// maps/build and maps/positions: building maps from image folders, lists, videos and
// descriptor files, with positions from pose CSVs or file names; appending; and every bad
// input with its own test and a check that the message names the file and the problem.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "io/error.hpp"
#include "io/npy.hpp"
#include "maps/build.hpp"
#include "maps/positions.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

void expect_message(const std::string& msg, std::initializer_list<std::string> parts) {
  for (const auto& p : parts)
    EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

// n images frame0.png .. frame{n-1}.png (natural order differs from string order at 10).
std::vector<std::string> write_images(const fs::path& dir, std::size_t n, std::uint64_t seed,
                                      const std::string& stem = "frame") {
  fs::create_directories(dir);
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string p = (dir / (stem + std::to_string(i) + ".png")).string();
    cv::imwrite(p, test::random_image(48, 64, CV_8UC3, seed * 1000 + i));
    paths.push_back(p);
  }
  return paths;
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// Frames along the x axis every `spacing` metres starting at x0.
std::string poses_csv(std::size_t n, double x0, double spacing, double y = 0) {
  std::string s = "frame,timestamp,x,y\n";
  for (std::size_t i = 0; i < n; ++i)
    s += std::to_string(i) + "," + std::to_string(0.1 * i) + "," +
         std::to_string(x0 + spacing * i) + "," + std::to_string(y) + "\n";
  return s;
}

class MapBuild : public ::testing::Test {
 protected:
  MapBuild() : describer_(DescriptorConfig{}) {}
  DriveInput drive(const std::string& name, const std::string& path,
                   const std::string& poses = "") {
    DriveInput d;
    d.name = name;
    d.path = path;
    d.poses = poses;
    return d;
  }
  std::string build_error(const std::vector<DriveInput>& drives, BuildOptions o = {}) {
    return message_of([&] { build_map(describer_, drives, o); });
  }
  TempDir tmp_;
  Describer describer_;
};

TEST_F(MapBuild, FoldersWithPosesGiveDescriptorsFramesAndCorrespondences) {
  const auto a_paths = write_images(tmp_.path() / "a", 12, 1);
  write_images(tmp_.path() / "b", 8, 2);
  write_text(tmp_.file("a.csv"), poses_csv(12, 0.0, 10.0));
  write_text(tmp_.file("b.csv"), poses_csv(8, 3.0, 10.0, 4.0));  // 5 m beside a
  DriveInput a = drive("a", tmp_.file("a"), tmp_.file("a.csv"));
  a.condition = "day";
  BuildOptions o;
  o.radius_m = 6.0;
  std::size_t calls = 0;
  o.progress = [&](const BuildProgress& p) {
    ++calls;
    EXPECT_LE(p.done, p.total);
  };
  const Map map = build_map(describer_, {a, drive("b", tmp_.file("b"), tmp_.file("b.csv"))}, o);
  EXPECT_EQ(calls, 20u);
  ASSERT_EQ(map.sequence_count(), 2u);
  EXPECT_EQ(map.descriptor_spec().mismatch(describer_.spec()), "");
  EXPECT_EQ(map.metadata().count("created"), 1u);
  const Sequence& s = map.sequence(0);
  EXPECT_EQ(s.condition(), "day");
  ASSERT_EQ(s.size(), 12u);
  // Natural order: frame2 before frame10; the descriptors are describe_images'.
  EXPECT_EQ(s.source(2), fs::absolute(a_paths[2]).lexically_normal().string());
  EXPECT_EQ(s.source(10), fs::absolute(a_paths[10]).lexically_normal().string());
  const DescribedImages ref = describe_images(describer_, a_paths);
  EXPECT_TRUE(same_contents(ref.descriptors, s.descriptors()));
  EXPECT_EQ(s.position(3).x, 30.0);
  EXPECT_NEAR(s.timestamp(3), 0.3, 1e-12);
  EXPECT_EQ(map.position_frame().kind, PositionKind::Metric);
  // b frame k at x = 3 + 10k, y = 4 is 5 m from a frame k: each b frame pairs with a frame k.
  EXPECT_EQ(map.correspondence_count(), 8u);
  for (std::uint32_t k = 0; k < 8; ++k) {
    const auto m = map.corresponding(1, k);
    ASSERT_EQ(m.size(), 1u) << k;
    EXPECT_EQ(map.ref(m[0]), (FrameRef{0, k}));
  }
}

TEST_F(MapBuild, ImageListAndIndexCorrespondences) {
  write_images(tmp_.path() / "imgs", 5, 3);
  write_text(tmp_.file("imgs/list.txt"), "# three of them\nframe4.png\n\nframe1.png\nframe3.png\n");
  BuildOptions o;
  o.correspondences = CorrespondenceRule::FrameIndex;
  const Map map = build_map(
      describer_, {drive("all", tmp_.file("imgs")), drive("list", tmp_.file("imgs/list.txt"))}, o);
  const Sequence& l = map.sequence(1);
  ASSERT_EQ(l.size(), 3u);
  EXPECT_NE(l.source(0).find("frame4.png"), std::string::npos);
  // Index = position in the list: list frames 0, 1, 2 pair with folder frames 0, 1, 2.
  EXPECT_EQ(map.correspondence_count(), 3u);
  EXPECT_EQ(map.ref(map.corresponding(1, 2)[0]), (FrameRef{0, 2}));
}

TEST_F(MapBuild, VideoEveryKthFrameWithInterpolatedPositions) {
  const std::string video = tmp_.file("drive.avi");
  {
    cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, cv::Size(64, 48));
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 12; ++i) w.write(test::random_image(48, 64, CV_8UC3, 50 + i));
  }
  // GPS at 2 Hz: positions between rows are interpolated at each frame's time (frame / fps).
  write_text(tmp_.file("gps.csv"), "time,x,y\n0,0,0\n0.5,5,10\n0.8,8,16\n");
  DriveInput d = drive("v", video, tmp_.file("gps.csv"));
  d.video_step = 3;
  const Map map = build_map(describer_, {d}, {});
  const Sequence& s = map.sequence(0);
  EXPECT_EQ(s.source_kind(), SourceKind::Video);
  ASSERT_EQ(s.size(), 4u);
  EXPECT_EQ(s.index(3), 9u);
  EXPECT_NEAR(s.timestamp(2), 0.6, 1e-12);
  EXPECT_NEAR(s.position(1).x, 3.0, 1e-9);  // t = 0.3
  EXPECT_NEAR(s.position(2).y, 12.0, 1e-9);
  EXPECT_FALSE(s.position(3).known());  // t = 0.9: after the last GPS row
  EXPECT_EQ(s.source(0), fs::absolute(video).lexically_normal().string());
}

TEST_F(MapBuild, PrecomputedDescriptorsAndDescriptorOnlyDrives) {
  const auto paths = write_images(tmp_.path() / "a", 6, 4);
  const DescribedImages got = describe_images(describer_, paths);
  write_npy(tmp_.file("a.npy"), got.descriptors);
  DriveInput pre = drive("pre", tmp_.file("a"));
  pre.descriptors = tmp_.file("a.npy");
  write_text(tmp_.file("npy.csv"), "frame,x,y\n0,1,1\n5,2,2\n");
  const Map map =
      build_map(describer_, {pre, drive("only", tmp_.file("a.npy"), tmp_.file("npy.csv"))}, {});
  EXPECT_TRUE(same_contents(map.sequence(0).descriptors(), got.descriptors));
  EXPECT_EQ(map.sequence(0).source_kind(), SourceKind::Images);
  EXPECT_EQ(map.sequence(1).source_kind(), SourceKind::Descriptors);
  EXPECT_EQ(map.sequence(1).known_positions(), 2u);
  EXPECT_EQ(map.sequence(1).position(5).x, 2.0);

  write_npy(tmp_.file("short.npy"), got.descriptors.copy_rows(0, 4));
  pre.descriptors = tmp_.file("short.npy");
  expect_message(build_error({pre}), {"drive 'pre'", "short.npy", "has 4 rows", "6 images"});
}

TEST_F(MapBuild, ExternalDescriptorsRecordKindAndSize) {
  DescriptorMatrix f = DescriptorMatrix::floats(5, 16);
  for (std::size_t r = 0; r < 5; ++r) f.mutable_vec(r)[r] = 1.0f;
  write_npy(tmp_.file("netvlad.npy"), f);
  Map map = build_external_map({drive("x", tmp_.file("netvlad.npy"))}, {});
  EXPECT_EQ(map.descriptor_spec().method, "external");
  EXPECT_EQ(map.descriptor_spec().dims, 16u);
  EXPECT_EQ(map.descriptor_spec().kind, DescriptorKind::Float);
  write_npy(tmp_.file("other.npy"), DescriptorMatrix::floats(3, 8));
  expect_message(
      message_of([&] { append_external_drives(map, {drive("y", tmp_.file("other.npy"))}, {}); }),
      {"drive 'y'", "other.npy", "float descriptors of 8"});
  write_images(tmp_.path() / "imgs", 2, 5);
  expect_message(
      message_of([&] { append_external_drives(map, {drive("z", tmp_.file("imgs"))}, {}); }),
      {"drive 'z'", "external descriptors"});
  EXPECT_EQ(map.sequence_count(), 1u);
}

TEST_F(MapBuild, UtmCoordinatesFromFileNames) {
  fs::create_directories(tmp_.path() / "vpr");
  const char* names[] = {"@0543256.96@4178906.70@10@S@037.75591@-122.50112@.png",
                         "@0543266.96@4178916.70@10@S@037.75600@-122.50100@.png"};
  for (int i = 0; i < 2; ++i)
    cv::imwrite((tmp_.path() / "vpr" / names[i]).string(), test::random_image(48, 64, CV_8UC3, i));
  const Map map = build_map(describer_, {drive("vpr", tmp_.file("vpr"))}, {});
  EXPECT_EQ(map.position_frame().kind, PositionKind::Metric);
  EXPECT_DOUBLE_EQ(map.sequence(0).position(1).x, 543266.96);
  EXPECT_DOUBLE_EQ(map.sequence(0).position(1).y, 4178916.70);
  EXPECT_FALSE(utm_from_file_name("/x/@abc@1@.png").has_value());
  EXPECT_FALSE(utm_from_file_name("/x/frame1.png").has_value());
}

TEST_F(MapBuild, LatLonIsProjectedAboutTheMapsFirstPosition) {
  write_images(tmp_.path() / "a", 3, 6);
  write_images(tmp_.path() / "b", 3, 7);
  write_text(tmp_.file("a.csv"), "frame,lat,lon\n0,59.9,10.7\n1,59.9001,10.7\n2,,\n");
  write_text(tmp_.file("b.csv"), "frame,latitude,longitude\n0,59.90005,10.7\n");
  Map map = build_map(describer_,
                      {drive("a", tmp_.file("a"), tmp_.file("a.csv")),
                       drive("b", tmp_.file("b"), tmp_.file("b.csv"))},
                      {});
  EXPECT_EQ(map.position_frame().kind, PositionKind::LatLon);
  EXPECT_EQ(map.position_frame().origin_lat, 59.9);
  EXPECT_EQ(map.sequence(0).position(0).x, 0.0);
  EXPECT_NEAR(map.sequence(0).position(1).y, 11.14, 0.05);  // 0.0001 deg of latitude
  EXPECT_FALSE(map.sequence(0).position(2).known());
  EXPECT_NEAR(map.sequence(1).position(0).y, 5.57, 0.05);
  EXPECT_EQ(map.correspondence_count(), 2u);  // b0 is 5.6 m from both a0 and a1
  write_text(tmp_.file("c.csv"), "frame,x,y\n0,1,1\n");
  write_images(tmp_.path() / "c", 1, 8);
  expect_message(message_of([&] {
                   append_drives(map, describer_, {drive("c", tmp_.file("c"), tmp_.file("c.csv"))},
                                 {});
                 }),
                 {"drive 'c'", "c.csv", "x/y metres", "lat/lon", "one kind"});
  EXPECT_EQ(map.sequence_count(), 2u);
}

TEST_F(MapBuild, GroupingMakesOneFramePerGroup) {
  DescriptorConfig c;
  c.group = 2;
  const Describer grouped(c);
  write_images(tmp_.path() / "a", 5, 9);
  write_text(tmp_.file("a.csv"), poses_csv(5, 0, 1));
  const Map map = build_map(grouped, {drive("a", tmp_.file("a"), tmp_.file("a.csv"))}, {});
  const Sequence& s = map.sequence(0);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s.index(2), 4u);
  EXPECT_EQ(s.position(1).x, 2.0);
  EXPECT_NE(s.source(1).find("frame2.png"), std::string::npos);
}

TEST_F(MapBuild, AppendAddsPairsToTheNewDriveOnly) {
  write_images(tmp_.path() / "a", 4, 1);
  write_images(tmp_.path() / "b", 4, 2);
  write_text(tmp_.file("p.csv"), poses_csv(4, 0, 10));
  Map map = build_map(describer_, {drive("a", tmp_.file("a"), tmp_.file("p.csv"))}, {});
  const auto old_codes = map.sequence(0).descriptors().clone();
  append_drives(map, describer_, {drive("b", tmp_.file("b"), tmp_.file("p.csv"))}, {});
  EXPECT_TRUE(same_contents(old_codes, map.sequence(0).descriptors()));
  EXPECT_EQ(map.correspondence_count(), 4u);
  EXPECT_EQ(map.metadata().count("modified"), 1u);
  expect_message(
      message_of([&] { append_drives(map, describer_, {drive("b", tmp_.file("b"))}, {}); }),
      {"drive 'b'", "already has a sequence"});
}

// --- bad inputs -------------------------------------------------------------------------

TEST_F(MapBuild, MissingFolder) {
  expect_message(build_error({drive("a", tmp_.file("nope"))}),
                 {"drive 'a'", tmp_.file("nope"), "no such folder or file"});
}

TEST_F(MapBuild, CorruptImageStopsTheBuildListingIt) {
  write_images(tmp_.path() / "a", 4, 1);
  write_text(tmp_.file("a/frame2.png"), "not a png");
  expect_message(build_error({drive("a", tmp_.file("a"))}),
                 {"drive 'a'", "1 of 4 images", "frame2.png", "cannot read image"});
}

TEST_F(MapBuild, CorruptImageSkippedAndRecordedWhenAsked) {
  write_images(tmp_.path() / "a", 4, 1);
  write_text(tmp_.file("a/frame2.png"), "");
  write_text(tmp_.file("a.csv"), poses_csv(4, 0, 10));
  BuildOptions o;
  o.skip_unreadable = true;
  const Map map = build_map(describer_, {drive("a", tmp_.file("a"), tmp_.file("a.csv"))}, o);
  const Sequence& s = map.sequence(0);
  ASSERT_EQ(s.size(), 3u);
  ASSERT_EQ(s.skipped().size(), 1u);
  EXPECT_EQ(s.skipped()[0].index, 2u);
  EXPECT_NE(s.skipped()[0].path.find("frame2.png"), std::string::npos);
  EXPECT_EQ(s.index(2), 3u);         // the gap is kept
  EXPECT_EQ(s.position(2).x, 30.0);  // and poses follow the frame numbers
}

TEST_F(MapBuild, EmptyDrive) {
  fs::create_directories(tmp_.path() / "empty");
  expect_message(build_error({drive("e", tmp_.file("empty"))}),
                 {"drive 'e'", "empty", "holds no images"});
  write_text(tmp_.file("list.txt"), "# nothing\n\n");
  expect_message(build_error({drive("l", tmp_.file("list.txt"))}),
                 {"drive 'l'", "list.txt", "image list is empty"});
  write_text(tmp_.file("empty.avi"), "");
  expect_message(build_error({drive("v", tmp_.file("empty.avi"))}),
                 {"drive 'v'", "empty.avi", "cannot open the video"});
}

TEST_F(MapBuild, PoseCsvWithAMissingColumn) {
  write_images(tmp_.path() / "a", 2, 1);
  write_text(tmp_.file("p.csv"), "frame,x\n0,1\n1,2\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("p.csv"))}),
                 {"drive 'a'", "p.csv", "has column 'x' but not its partner"});
  write_text(tmp_.file("q.csv"), "frame,speed\n0,1\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("q.csv"))}),
                 {"q.csv", "no position columns", "frame,speed"});
  write_text(tmp_.file("r.csv"), "x,y\n0,1\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("r.csv"))}),
                 {"r.csv", "no frame or timestamp column"});
  write_text(tmp_.file("s.csv"), "0,1,2\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("s.csv"))}),
                 {"s.csv:1", "header"});
}

TEST_F(MapBuild, PoseCsvWithANonNumber) {
  write_images(tmp_.path() / "a", 3, 1);
  write_text(tmp_.file("p.csv"), "frame,x,y\n0,1,2\n# comment\n1,abc,3\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("p.csv"))}),
                 {"drive 'a'", "p.csv:4", "column 'x'", "'abc' is not a number"});
  write_text(tmp_.file("q.csv"), "frame,x,y\n0,1,2\n1.5,1,1\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("q.csv"))}),
                 {"q.csv:3", "'1.5' is not a frame number"});
  write_text(tmp_.file("r.csv"), "frame,x,y\n0,1,2\n1,1\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("r.csv"))}),
                 {"r.csv:3", "2 fields, but the header has 3"});
}

TEST_F(MapBuild, PoseCsvNamingFramesTheDriveDoesNotHave) {
  write_images(tmp_.path() / "a", 3, 1);
  write_text(tmp_.file("p.csv"), "frame,x,y\n0,1,2\n7,1,1\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("p.csv"))}),
                 {"p.csv:3", "frame 7", "3 frames"});
  write_text(tmp_.file("q.csv"), "frame,x,y\n0,1,2\n0,1,1\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("q.csv"))}),
                 {"q.csv:3", "frame 0 already appeared on line 2"});
  write_text(tmp_.file("t.csv"), "timestamp,x,y\n0,1,2\n");
  expect_message(build_error({drive("a", tmp_.file("a"), tmp_.file("t.csv"))}),
                 {"t.csv", "no frame column", "no timestamps"});
}

TEST_F(MapBuild, DriveWhoseDescriptorSpecDiffers) {
  write_images(tmp_.path() / "a", 2, 1);
  Map map = build_map(describer_, {drive("a", tmp_.file("a"))}, {});
  DescriptorConfig c;
  c.ldb_selection = full_ldb_selection();
  const Describer full(c);
  expect_message(message_of([&] { append_drives(map, full, {drive("b", tmp_.file("a"))}, {}); }),
                 {"configured descriptor is not the map's", "dims differs", "1386", "256"});
  DescriptorConfig g;
  g.channels = {ChannelSpec::green()};
  expect_message(
      message_of([&] { append_drives(map, Describer(g), {drive("b", tmp_.file("a"))}, {}); }),
      {"channels differs", "green", "grey"});
  EXPECT_EQ(map.sequence_count(), 1u);
}

TEST_F(MapBuild, BadNamesAndDuplicates) {
  write_images(tmp_.path() / "a", 2, 1);
  expect_message(build_error({drive("a b", tmp_.file("a"))}), {"drive 'a b'", "may only hold"});
  expect_message(build_error({drive("a", tmp_.file("a")), drive("a", tmp_.file("a"))}),
                 {"drive 'a'", "given twice"});
}

TEST(PoseTable, SeparatorsQuotesAndAliases) {
  TempDir tmp;
  write_text(tmp.file("p.csv"), "Frame_Index; \"Easting\" ;NORTHING\n 0 ; 1.5 ;-2e3\n1;;\n");
  const PoseTable t = read_pose_table(tmp.file("p.csv"));
  EXPECT_TRUE(t.has_frame);
  EXPECT_FALSE(t.has_timestamp);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].value.x, 1.5);
  EXPECT_EQ(t.rows[0].value.y, -2000.0);
  EXPECT_FALSE(t.rows[1].value.known());
  write_text(tmp.file("w.csv"), "t lat lon\n0.5 45 7\n");
  const PoseTable w = read_pose_table(tmp.file("w.csv"));
  EXPECT_EQ(w.kind, PositionKind::LatLon);
  EXPECT_EQ(w.rows[0].timestamp, 0.5);
  write_text(tmp.file("l.csv"), "frame,lat,lon\n0,95,7\n");
  expect_message(message_of([&] { read_pose_table(tmp.file("l.csv")); }),
                 {"l.csv:2", "out of range"});
  expect_message(message_of([&] { read_pose_table(tmp.file("none.csv")); }),
                 {"none.csv", "no such pose file"});
}

}  // namespace
}  // namespace seqloc
