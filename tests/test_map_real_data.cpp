// Maps built from real images (../shared/data: Nordland summer/winter, the Corridor) and
// from synthetic drives (synth/synth) straight from their poses.csv. The real-data
// tests skip with a message when ../shared is absent (a fresh clone has none).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "io/error.hpp"
#include "maps/build.hpp"
#include "maps/map_io.hpp"
#include "maps/topology.hpp"
#include "synth/synth.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::string data_dir(const std::string& name) {
  return (fs::path(test::shared_dir()) / "data" / name).string();
}

#define SKIP_WITHOUT(dir)                          \
  if (!fs::is_directory(dir))                      \
  GTEST_SKIP() << "real data not found at " << dir \
               << " (the ../shared folder beside the checkout); skipping this test"

DriveInput drive(const std::string& name, const std::string& path, const std::string& condition,
                 const std::string& poses = "") {
  DriveInput d;
  d.name = name;
  d.path = path;
  d.condition = condition;
  d.poses = poses;
  return d;
}

TEST(MapRealData, NordlandSummerAndWinterByFrameNumber) {
  const std::string root = data_dir("nordland_summer_winter");
  SKIP_WITHOUT(root);
  const Describer describer{DescriptorConfig{}};
  BuildOptions o;
  o.correspondences = CorrespondenceRule::FrameIndex;
  const Map map = build_map(
      describer,
      {drive("summer", root + "/summer", "summer"), drive("winter", root + "/winter", "winter")},
      o);
  ASSERT_EQ(map.sequence_count(), 2u);
  EXPECT_EQ(map.sequence(0).size(), 1788u);
  EXPECT_EQ(map.sequence(1).size(), 1788u);
  // Natural order: images-00010 .. images-17880; the same number is the same place.
  EXPECT_NE(map.sequence(0).source(0).find("images-00010.png"), std::string::npos);
  EXPECT_NE(map.sequence(1).source(1787).find("images-17880.png"), std::string::npos);
  EXPECT_EQ(map.correspondence_count(), 1788u);
  for (std::uint32_t j : {0u, 500u, 1787u}) {
    const auto m = map.corresponding(1, j);
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(map.ref(m[0]), (FrameRef{0, j}));
  }
  const MapTopology topo(map);
  EXPECT_EQ(topo.place_count(), 1788u);
  EXPECT_EQ(topo.shared_place_count(), 1788u);
  EXPECT_EQ(topo.place_of(map.id(0, 42)), topo.place_of(map.id(1, 42)));

  // Saved and loaded: the same map, descriptors memory-mapped.
  TempDir tmp;
  save_map(map, tmp.file("nordland"));
  const DescriptorSpec spec = describer.spec();
  const Map back = load_map(tmp.file("nordland"), {true, true, &spec});
  EXPECT_TRUE(same_contents(map.sequence(1).descriptors(), back.sequence(1).descriptors()));
  EXPECT_EQ(back.correspondences(), map.correspondences());
  EXPECT_EQ(back.sequence(0).source(17), map.sequence(0).source(17));
}

TEST(MapRealData, CorridorReferenceAndQueryAppended) {
  const std::string root = data_dir("corridor");
  SKIP_WITHOUT(root);
  const Describer describer{DescriptorConfig{}};
  BuildOptions o;
  o.correspondences = CorrespondenceRule::FrameIndex;
  TempDir tmp;
  save_map(build_map(describer, {drive("ref", root + "/ref", "first pass")}, o), tmp.file("c"));
  Map map = load_map(tmp.file("c"));
  append_drives(map, describer, {drive("query", root + "/query", "shifted")}, o);
  save_map(map, tmp.file("c"), {true});
  const Map back = load_map(tmp.file("c"));
  ASSERT_EQ(back.sequence_count(), 2u);
  EXPECT_EQ(back.sequence(0).size(), 111u);
  EXPECT_EQ(back.sequence(1).size(), 111u);
  // ground_truth.csv: query k matches references k-2 .. k+2; the frame-number pairing
  // gives each query its central match.
  EXPECT_EQ(back.correspondence_count(), 111u);
  EXPECT_EQ(back.ref(back.corresponding(1, 55)[0]), (FrameRef{0, 55}));
  EXPECT_EQ(back.sequence(1).condition(), "shifted");
}

TEST(MapSynth, DrivesBuildIntoAMapFromTheirPosesCsv) {
  TempDir tmp;
  SynthOptions so;
  so.seed = 3;
  so.image_size = {64, 48};
  so.route_length_m = 150;
  so.traversals = {synth_traversal("day", "day"), synth_traversal("night", "night")};
  so.traversals[1].spacing_m = 2.0;  // drives are not synchronised
  const SynthResult drives = write_synth_drives(tmp.file("synth"), so);
  const Describer describer{DescriptorConfig{}};
  BuildOptions o;
  o.radius_m = 25.0;
  const std::string out = tmp.file("synth");
  const Map map = build_map(describer,
                            {drive("day", out + "/day", "day", out + "/day/poses.csv"),
                             drive("night", out + "/night", "night", out + "/night/poses.csv")},
                            o);
  ASSERT_EQ(map.sequence_count(), 2u);
  const std::vector<SynthFrame> day = read_synth_poses(out + "/day/poses.csv");
  const std::vector<SynthFrame> night = read_synth_poses(out + "/night/poses.csv");
  ASSERT_EQ(map.sequence(0).size(), day.size());
  ASSERT_EQ(map.sequence(1).size(), night.size());
  for (std::size_t j = 0; j < night.size(); ++j) {
    EXPECT_EQ(map.sequence(1).position(j).x, night[j].x);
    EXPECT_EQ(map.sequence(1).position(j).y, night[j].y);
    EXPECT_NEAR(map.sequence(1).timestamp(j), night[j].timestamp, 1e-9);
  }
  // Against the generator's own ground truth (x/y within R): every correspondence is a
  // true match, and every night frame with a true match has a correspondence.
  const auto truth = synth_ground_truth(night, day, 25.0, SynthMatchBy::XY);
  std::size_t with_truth = 0;
  for (std::uint32_t j = 0; j < night.size(); ++j) {
    const auto m = map.corresponding(1, j);
    if (!truth[j].empty()) {
      ++with_truth;
      EXPECT_FALSE(m.empty()) << "night frame " << j;
    }
    for (FrameId id : m) {
      const FrameRef r = map.ref(id);
      EXPECT_EQ(r.sequence, 0u);
      EXPECT_NE(std::find(truth[j].begin(), truth[j].end(), r.frame), truth[j].end())
          << "night " << j << " - day " << r.frame;
    }
  }
  EXPECT_GT(with_truth, night.size() / 2);
  EXPECT_EQ(drives.traversals.size(), 2u);
}

}  // namespace
}  // namespace seqloc
