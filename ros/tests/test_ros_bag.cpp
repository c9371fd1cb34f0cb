// Bag drives through the `seqloc` command line: a bag written here from Nordland images
// gives the map the folder of the same images gives (same codes, same checksums); positions
// from PoseStamped / Odometry / NavSatFix topics matched by stamp; --every and
// --min-distance; clear errors for a missing topic, a truncated bag, an unknown encoding.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "io/image_list.hpp"
#include "maps/map_io.hpp"
#include "ros/tests/bag_fixtures.hpp"

namespace seqloc::test {
namespace {

namespace fs = std::filesystem;

const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

std::string bytes_of(const DescriptorMatrix& m) {
  std::string s;
  for (std::size_t r = 0; r < m.rows(); ++r)
    s.append(reinterpret_cast<const char*>(m.code(r)), m.row_bytes());
  return s;
}

const MapFile* find_file(const std::vector<MapFile>& files, const std::string& name) {
  for (const auto& f : files)
    if (f.name == name) return &f;
  return nullptr;
}

std::vector<std::string> first_images(const std::string& season, std::size_t n) {
  std::vector<std::string> all = list_images(nordland(season));
  if (all.size() > n) all.resize(n);
  return all;
}

std::string write_list(const TempDir& dir, const std::string& name,
                       const std::vector<std::string>& paths) {
  std::ofstream out(dir.file(name));
  for (const auto& p : paths) out << p << "\n";
  return dir.file(name);
}

class BagDrive : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!have_nordland()) GTEST_SKIP() << "../shared/data/nordland_summer_winter not found";
  }
  TempDir dir;
};

// A metrics.csv of `seqloc eval` without its time rows: every metric that must not depend on
// the machine.
std::string untimed(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line))
    if (line.find(",time_") == std::string::npos) out += line + "\n";
  return out;
}

TEST_F(BagDrive, TheWholeNordlandSummerBagBuildsTheFolderMap) {
  const std::vector<std::string> images = list_images(nordland("summer"));
  ASSERT_EQ(images.size(), 1788u);
  {
    rosbag::Bag bag(dir.file("summer.bag"), rosbag::bagmode::Write);
    write_images(bag, "/camera/image_raw", images, ImageKind::Rgb8);
  }
  const CommandRun from_bag =
      run_seqloc("build-map --config " + kConfig +
                     " --drive summer=summer.bag:/camera/image_raw --out bag_map",
                 dir);
  ASSERT_EQ(from_bag.code, 0) << from_bag.out;
  const CommandRun from_folder =
      run_seqloc("build-map --config " + kConfig + " --drive summer=" + nordland("summer") +
                     " --out folder_map",
                 dir);
  ASSERT_EQ(from_folder.code, 0) << from_folder.out;

  const Map a = load_map(dir.file("bag_map"));
  const Map b = load_map(dir.file("folder_map"));
  ASSERT_EQ(a.sequence(0).size(), 1788u);
  ASSERT_EQ(b.sequence(0).size(), 1788u);
  EXPECT_EQ(bytes_of(a.sequence(0).descriptors()), bytes_of(b.sequence(0).descriptors()));
  const auto fa = map_files(dir.file("bag_map"));
  const auto fb = map_files(dir.file("folder_map"));
  const MapFile* da = find_file(fa, "summer.descriptors.npy");
  const MapFile* db = find_file(fb, "summer.descriptors.npy");
  ASSERT_TRUE(da && db);
  EXPECT_EQ(da->crc32, db->crc32);
  EXPECT_EQ(da->bytes, db->bytes);
  EXPECT_EQ(slurp(dir.file("bag_map/summer.descriptors.npy")),
            slurp(dir.file("folder_map/summer.descriptors.npy")));
  // The bag's frames: message numbers, header stamps, the bag and topic as the source.
  EXPECT_EQ(a.sequence(0).source_kind(), SourceKind::Video);
  EXPECT_EQ(a.sequence(0).video(),
            fs::canonical(dir.file("summer.bag")).string() + ":/camera/image_raw");
  for (std::size_t r : {0u, 1u, 917u, 1787u}) {
    EXPECT_EQ(a.sequence(0).index(r), r);
    EXPECT_NEAR(a.sequence(0).timestamp(r), stamp_of(r).toSec(), 1e-6);
  }
}

TEST_F(BagDrive, ACompressedImageBagGivesTheCodesOfItsPngFiles) {
  const std::vector<std::string> images = first_images("winter", 200);
  {
    rosbag::Bag bag(dir.file("w.bag"), rosbag::bagmode::Write);
    write_images(bag, "/camera/image_raw/compressed", images, ImageKind::Compressed);
  }
  const std::string list = write_list(dir, "w.txt", images);
  // "w.bag" alone: the bag's only image topic.
  ASSERT_EQ(run_seqloc("build-map --config " + kConfig + " --drive w=w.bag --out a", dir).code, 0);
  ASSERT_EQ(
      run_seqloc("build-map --config " + kConfig + " --drive w=" + list + " --out b", dir).code, 0);
  EXPECT_EQ(slurp(dir.file("a/w.descriptors.npy")), slurp(dir.file("b/w.descriptors.npy")));
  EXPECT_EQ(load_map(dir.file("a")).sequence(0).size(), 200u);
}

TEST_F(BagDrive, PositionsComeFromAPoseTopicMatchedByStamp) {
  const std::vector<std::string> images = first_images("summer", 100);
  {
    rosbag::Bag bag(dir.file("p.bag"), rosbag::bagmode::Write);
    write_images(bag, "/cam", images, ImageKind::Bgr8);
    // Poses at half the image rate (every 0.2 s, 20 m apart): images between two poses get
    // interpolated positions, 10 m per image.
    write_poses(bag, "/pose", 50, PoseKind::PoseStamped, 20.0, 0.2);
    write_poses(bag, "/odom", 50, PoseKind::Odometry, 20.0, 0.2);
    write_poses(bag, "/fix", 50, PoseKind::NavSatFix, 20.0, 0.2);
  }
  for (const std::string topic : {"/pose", "/odom"}) {
    const std::string out = "m" + topic.substr(1);
    const CommandRun r =
        run_seqloc("build-map --config " + kConfig + " --drive s=p.bag:/cam --poses-topic " +
                       topic + " --out " + out,
                   dir);
    ASSERT_EQ(r.code, 0) << r.out;
    const Map m = load_map(dir.file(out));
    EXPECT_EQ(m.position_frame().kind, PositionKind::Metric);
    ASSERT_EQ(m.sequence(0).size(), 100u);
    for (std::size_t k = 0; k < 100; ++k) {
      EXPECT_NEAR(m.sequence(0).position(k).x, 10.0 * static_cast<double>(k), 1e-6)
          << topic << " " << k;
      EXPECT_NEAR(m.sequence(0).position(k).y, 0.0, 1e-9);
    }
  }
  const CommandRun r = run_seqloc(
      "build-map --config " + kConfig + " --drive s=p.bag:/cam --poses-topic /fix --out mfix", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  const Map m = load_map(dir.file("mfix"));
  EXPECT_EQ(m.position_frame().kind, PositionKind::LatLon);
  for (std::size_t k = 0; k < 100; k += 9)  // metres north of the first fix
    // (the test's degrees per metre is a round figure: within 0.3 %)
    EXPECT_NEAR(m.sequence(0).position(k).y, 10.0 * static_cast<double>(k), 0.5 + 0.03 * k) << k;
}

TEST_F(BagDrive, EveryAndMinDistanceChooseTheFrames) {
  const std::vector<std::string> images = first_images("summer", 60);
  {
    rosbag::Bag bag(dir.file("e.bag"), rosbag::bagmode::Write);
    write_images(bag, "/cam", images, ImageKind::Rgb8);
    write_poses(bag, "/pose", 60, PoseKind::PoseStamped, 10.0);
  }
  auto indices = [&](const std::string& opts, const std::string& out) {
    const CommandRun r = run_seqloc(
        "build-map --config " + kConfig + " --drive s=e.bag:/cam " + opts + " --out " + out, dir);
    EXPECT_EQ(r.code, 0) << r.out;
    std::vector<std::size_t> v;
    if (r.code != 0) return v;
    const Map m = load_map(dir.file(out));
    for (std::size_t i = 0; i < m.sequence(0).size(); ++i) v.push_back(m.sequence(0).index(i));
    return v;
  };
  auto multiples = [](std::size_t step, std::size_t below) {
    std::vector<std::size_t> v;
    for (std::size_t k = 0; k < below; k += step) v.push_back(k);
    return v;
  };
  EXPECT_EQ(indices("--every 3", "a"), multiples(3, 60));
  // 10 m a frame: at least 25 m apart is every third frame.
  EXPECT_EQ(indices("--poses-topic /pose --min-distance 25", "b"), multiples(3, 60));
  EXPECT_EQ(indices("--poses-topic /pose --min-distance 25 --every 2", "c"), multiples(6, 60));
  // The kept frames' codes are the folder's codes of the same images.
  std::vector<std::string> third;
  for (std::size_t k = 0; k < 60; k += 3) third.push_back(images[k]);
  ASSERT_EQ(run_seqloc("build-map --config " + kConfig +
                           " --drive s=" + write_list(dir, "t.txt", third) + " --out d",
                       dir)
                .code,
            0);
  EXPECT_EQ(slurp(dir.file("b/s.descriptors.npy")), slurp(dir.file("d/s.descriptors.npy")));
  // The same options on a bag query: localize answers the frames the list of them gives.
  const CommandRun q = run_seqloc("localize --map d --config " + kConfig +
                                      " --query e.bag:/cam --poses-topic /pose --min-distance 25"
                                      " --out bag.csv",
                                  dir);
  ASSERT_EQ(q.code, 0) << q.out;
  const CommandRun l =
      run_seqloc("localize --map d --config " + kConfig + " --query t.txt --out list.csv", dir);
  ASSERT_EQ(l.code, 0) << l.out;
  EXPECT_GT(slurp(dir.file("list.csv")).size(), 20u * 10);
  EXPECT_EQ(slurp(dir.file("bag.csv")), slurp(dir.file("list.csv")));
}

TEST_F(BagDrive, LocalizeEvalCalibrateAndMapAddReadABagAsTheFolder) {
  const std::vector<std::string> map_images = first_images("summer", 400);
  const std::vector<std::string> query = first_images("winter", 300);
  ASSERT_EQ(run_seqloc("build-map --config " + kConfig +
                           " --drive summer=" + write_list(dir, "s.txt", map_images) + " --out map",
                       dir)
                .code,
            0);
  {
    rosbag::Bag bag(dir.file("q.bag"), rosbag::bagmode::Write);
    write_images(bag, "/camera/image_raw", query, ImageKind::Rgb8);
  }
  const CommandRun a = run_seqloc(
      "localize --map map --config " + kConfig + " --query q.bag:/camera/image_raw --out bag.csv",
      dir);
  ASSERT_EQ(a.code, 0) << a.out;
  const CommandRun b = run_seqloc("localize --map map --config " + kConfig + " --query " +
                                      write_list(dir, "q.txt", query) + " --out folder.csv",
                                  dir);
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_EQ(slurp(dir.file("bag.csv")), slurp(dir.file("folder.csv")));
  EXPECT_EQ(slurp(dir.file("bag.final.csv")), slurp(dir.file("folder.final.csv")));
  EXPECT_GT(slurp(dir.file("bag.csv")).size(), 300u * 10);
  // calibrate reads the bag as a recorded drive too: the same choice as on the folder.
  const CommandRun c = run_seqloc("calibrate --map map --config " + kConfig +
                                      " --query q.bag:/camera/image_raw --json bag.json",
                                  dir);
  ASSERT_EQ(c.code, 0) << c.out;
  const CommandRun d = run_seqloc(
      "calibrate --map map --config " + kConfig + " --query q.txt --json folder.json", dir);
  ASSERT_EQ(d.code, 0) << d.out;
  // Everything but the line naming the query is the same.
  auto without_query = [](const std::string& text) {
    std::istringstream in(text);
    std::string line, out;
    while (std::getline(in, line))
      if (line.find("\"query\"") == std::string::npos) out += line + "\n";
    return out;
  };
  // eval on the bag: the metrics of the folder.
  const CommandRun e = run_seqloc(
      "eval --map map --config " + kConfig +
          " --query q.bag:/camera/image_raw --methods graph --no-sweep --gt align:1 --out ev_bag",
      dir);
  ASSERT_EQ(e.code, 0) << e.out;
  const CommandRun f =
      run_seqloc("eval --map map --config " + kConfig +
                     " --query q.txt --methods graph --no-sweep --gt align:1 --out ev_folder",
                 dir);
  ASSERT_EQ(f.code, 0) << f.out;
  const std::string metrics = untimed(slurp(dir.file("ev_bag/metrics.csv")));
  EXPECT_NE(metrics.find("graph,accuracy_at_configured_m,"), std::string::npos) << metrics;
  EXPECT_EQ(metrics, untimed(slurp(dir.file("ev_folder/metrics.csv"))));
  // map add takes a bag drive too: the new sequence has the list's codes.
  const CommandRun g =
      run_seqloc("map add map --config " + kConfig +
                     " --drive winter=q.bag:/camera/image_raw --correspondences index",
                 dir);
  ASSERT_EQ(g.code, 0) << g.out;
  ASSERT_EQ(
      run_seqloc("build-map --config " + kConfig + " --drive winter=q.txt --out wmap", dir).code,
      0);
  EXPECT_EQ(slurp(dir.file("map/winter.descriptors.npy")),
            slurp(dir.file("wmap/winter.descriptors.npy")));
  EXPECT_EQ(load_map(dir.file("map")).sequence_count(), 2u);
  const std::string bag_json = slurp(dir.file("bag.json"));
  EXPECT_GT(bag_json.size(), 100u);
  EXPECT_EQ(without_query(bag_json), without_query(slurp(dir.file("folder.json"))));
}

// FAB-MAP reads its images through the same frame sources as the other methods: with a bag
// as the query and as the map (built with --every 2, so the map's frames are message
// numbers 0, 2, 4, ...), every method of `seqloc eval` and `seqloc fabmap eval` gives the
// answers it gives on the folders of the same images.
TEST_F(BagDrive, FabMapAndEveryEvalMethodReadBagsAsTheFolders) {
  const std::vector<std::string> summer = first_images("summer", 200);
  std::vector<std::string> every2;
  for (std::size_t k = 0; k < summer.size(); k += 2) every2.push_back(summer[k]);
  const std::vector<std::string> winter = first_images("winter", 80);
  std::vector<std::string> train = list_images(nordland("summer"));
  train = std::vector<std::string>(train.begin() + 1000, train.begin() + 1060);
  {
    rosbag::Bag bag(dir.file("m.bag"), rosbag::bagmode::Write);
    write_images(bag, "/cam", summer, ImageKind::Rgb8);
  }
  {
    rosbag::Bag bag(dir.file("q.bag"), rosbag::bagmode::Write);
    write_images(bag, "/camera/image_raw", winter, ImageKind::Rgb8);
  }
  write_list(dir, "m.txt", every2);
  write_list(dir, "q.txt", winter);
  write_list(dir, "train.txt", train);
  {
    std::string c = slurp(std::string(SEQLOC_SOURCE_DIR) + "/configs/fabmap.yaml");
    // Small and quick (upscale 1, 100 words): the point is the same answers, not good ones.
    c.replace(c.find("words: 1000"), 11, "words: 100");
    c.replace(c.find("upscale: 2.0"), 12, "upscale: 1.0");
    std::ofstream(dir.file("fab.yaml")) << c;
  }
  CommandRun r =
      run_seqloc("fabmap train --images train.txt --config fab.yaml --out fab.model", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_seqloc("build-map --config " + kConfig + " --drive summer=m.txt --out fmap", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_seqloc(
      "build-map --config " + kConfig + " --drive summer=m.bag:/cam --every 2 --out bmap", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_EQ(load_map(dir.file("bmap")).sequence(0).index(1), 2u);

  // Every method; the colour ones with the grey model (Nordland has no colour to train a
  // colour-constant stack on; the harness reads their images the same way).
  const std::string methods =
      " --methods graph,exact,fi,ablem,seqslam,fabmap,fabmap-group,fabmap-colour,"
      "fabmap-colour-group,graph-fabmap --ablem-length 20 --no-sweep --gt align:2"
      " --fabmap-model fab.model --fabmap-config fab.yaml"
      " --fabmap-colour-model fab.model --fabmap-colour-config fab.yaml";
  auto eval = [&](const std::string& map, const std::string& query, const std::string& out) {
    const CommandRun e = run_seqloc("eval --map " + map + " --config " + kConfig + " --query " +
                                        query + methods + " --out " + out,
                                    dir);
    EXPECT_EQ(e.code, 0) << e.out;
    return e;
  };
  eval("fmap", "q.txt", "ev_folder");
  eval("bmap", "q.bag:/camera/image_raw", "ev_bags");
  const std::string answers = slurp(dir.file("ev_folder/answers.csv"));
  for (const char* m : {"fabmap,", "fabmap-group,", "fabmap-colour,", "fabmap-colour-group,",
                        "graph-fabmap,", "seqslam,", "ablem,"})
    EXPECT_NE(answers.find(std::string("\n") + m + "40,1,summer,"), std::string::npos)
        << m << "\n"
        << answers.substr(0, 400);
  EXPECT_EQ(slurp(dir.file("ev_bags/answers.csv")), answers);
  const std::string metrics = untimed(slurp(dir.file("ev_folder/metrics.csv")));
  EXPECT_NE(metrics.find("fabmap-group,"), std::string::npos) << metrics;
  EXPECT_EQ(untimed(slurp(dir.file("ev_bags/metrics.csv"))), metrics);

  // seqloc fabmap eval: the same answers and cost matrix from the bags.
  const std::string fe = "fabmap eval --model fab.model --config fab.yaml --gt align:2 ";
  r = run_seqloc(fe + "--map fmap --query q.txt --answers fa.csv --matrix fa.npy", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_seqloc(fe + "--map bmap --query q.bag:/camera/image_raw --answers ba.csv --matrix ba.npy",
                 dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GT(slurp(dir.file("fa.csv")).size(), 80u * 10);
  EXPECT_EQ(slurp(dir.file("ba.csv")), slurp(dir.file("fa.csv")));
  EXPECT_EQ(slurp(dir.file("ba.npy")), slurp(dir.file("fa.npy")));

  // calibrate on the bag map and bag query: the folder's choice.
  r = run_seqloc("calibrate --map bmap --config " + kConfig +
                     " --query q.bag:/camera/image_raw --gt align:2 --json bags.json",
                 dir);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_seqloc(
      "calibrate --map fmap --config " + kConfig + " --query q.txt --gt align:2 --json folder.json",
      dir);
  ASSERT_EQ(r.code, 0) << r.out;
  auto without_paths = [](const std::string& text) {
    std::istringstream in(text);
    std::string line, out;
    while (std::getline(in, line))
      if (line.find("\"query\"") == std::string::npos && line.find("\"map\"") == std::string::npos)
        out += line + "\n";
    return out;
  };
  EXPECT_GT(slurp(dir.file("bags.json")).size(), 100u);
  EXPECT_EQ(without_paths(slurp(dir.file("bags.json"))),
            without_paths(slurp(dir.file("folder.json"))));

  // localize on the bag map with the bag query: the folders' results.
  r = run_seqloc(
      "localize --map bmap --config " + kConfig + " --query q.bag:/camera/image_raw --out lb.csv",
      dir);
  ASSERT_EQ(r.code, 0) << r.out;
  r = run_seqloc("localize --map fmap --config " + kConfig + " --query q.txt --out lf.csv", dir);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(slurp(dir.file("lb.csv")), slurp(dir.file("lf.csv")));
  EXPECT_EQ(slurp(dir.file("lb.final.csv")), slurp(dir.file("lf.final.csv")));

  // The bag a map was built from is gone: FAB-MAP names the sequence and the bag.
  fs::remove(dir.file("m.bag"));
  r = run_seqloc("eval --map bmap --config " + kConfig +
                     " --query q.txt --methods fabmap --fabmap-model fab.model"
                     " --fabmap-config fab.yaml --gt align:2 --out ev_gone",
                 dir);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("map sequence summer"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("m.bag"), std::string::npos) << r.out;
}

TEST_F(BagDrive, BadBagsGiveClearErrors) {
  const std::vector<std::string> images = first_images("summer", 40);
  {
    rosbag::Bag bag(dir.file("b.bag"), rosbag::bagmode::Write);
    write_images(bag, "/camera/image_raw", images, ImageKind::Rgb8);
    write_poses(bag, "/pose", 40, PoseKind::PoseStamped, 10.0);
  }
  const std::string bag = fs::canonical(dir.file("b.bag")).string();
  auto build = [&](const std::string& drive, const std::string& more = "") {
    return run_seqloc(
        "build-map --config " + kConfig + " --drive s=" + drive + " " + more + " --out x", dir);
  };
  // A topic the bag does not have: named, with the image topics it has.
  CommandRun r = build(bag + ":/camera/nope");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(bag), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/camera/nope"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/camera/image_raw (sensor_msgs/Image)"), std::string::npos) << r.out;
  // A topic of another type.
  r = build(bag + ":/pose");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("geometry_msgs/PoseStamped, not sensor_msgs/Image"), std::string::npos)
      << r.out;
  // A poses topic it does not have; --min-distance without positions.
  r = build(bag + ":/camera/image_raw", "--poses-topic /gps/fix");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("/gps/fix"), std::string::npos) << r.out;
  r = build(bag + ":/camera/image_raw", "--min-distance 5");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--min-distance needs positions"), std::string::npos) << r.out;
  // A missing bag.
  r = build(dir.file("none.bag") + ":/camera/image_raw");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("none.bag: no such bag file"), std::string::npos) << r.out;
  // A truncated bag (a recording cut off: its index at the end is gone).
  const std::string cut = dir.file("cut.bag");
  fs::copy_file(bag, cut);
  fs::resize_file(cut, fs::file_size(cut) * 6 / 10);
  r = build(cut + ":/camera/image_raw");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(cut + ":/camera/image_raw"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("terminate"), std::string::npos) << r.out;
  // Not a bag at all.
  { std::ofstream(dir.file("junk.bag")) << "this is not a bag\n"; }
  r = build(dir.file("junk.bag") + ":/camera/image_raw");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("junk.bag"), std::string::npos) << r.out;
  // An encoding no one knows: the bag and the topic named, and the encoding.
  {
    rosbag::Bag b2(dir.file("enc.bag"), rosbag::bagmode::Write);
    sensor_msgs::Image m = ros1::message_from_image(cv::Mat(32, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
    m.encoding = "weird42";
    m.header.stamp = stamp_of(0);
    b2.write("/camera/image_raw", stamp_of(0), m);
  }
  r = build(dir.file("enc.bag") + ":/camera/image_raw");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("enc.bag:/camera/image_raw"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("weird42"), std::string::npos) << r.out;
  // An image whose data is shorter than its size says: one bad frame, listed (or skipped
  // with --skip-unreadable).
  {
    rosbag::Bag b3(dir.file("short.bag"), rosbag::bagmode::Write);
    write_images(b3, "/cam", first_images("summer", 5), ImageKind::Rgb8);
    sensor_msgs::Image m = ros1::message_from_image(cv::Mat(32, 64, CV_8UC3, cv::Scalar(1, 2, 3)));
    m.data.resize(100);
    m.header.stamp = stamp_of(5);
    b3.write("/cam", stamp_of(5), m);
  }
  r = build(dir.file("short.bag") + ":/cam");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("short.bag:/cam#5: image data shorter"), std::string::npos) << r.out;
  r = build(dir.file("short.bag") + ":/cam", "--skip-unreadable");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(load_map(dir.file("x")).sequence(0).size(), 5u);
  // The same errors when a bad bag is the query drive of localize, eval or calibrate.
  for (const std::string& cmd :
       {std::string("localize --map x --config ") + kConfig + " --out l.csv",
        std::string("eval --map x --config ") + kConfig + " --methods graph --out ev",
        std::string("calibrate --map x --config ") + kConfig}) {
    r = run_seqloc(cmd + " --query " + cut + ":/camera/image_raw", dir);
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_NE(r.out.find(cut + ":/camera/image_raw"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
    r = run_seqloc(cmd + " --query " + bag + ":/camera/nope", dir);
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_NE(r.out.find("the bag has no topic /camera/nope"), std::string::npos) << r.out;
    r = run_seqloc(cmd + " --query " + dir.file("enc.bag") + ":/camera/image_raw", dir);
    EXPECT_EQ(r.code, 1) << cmd;
    EXPECT_NE(r.out.find("enc.bag:/camera/image_raw"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("weird42"), std::string::npos) << r.out;
  }
  // Bag options on a drive that is not a bag.
  fs::remove_all(dir.file("x"));
  r = build(nordland("summer"), "--poses-topic /pose");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("for recorded drives"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace seqloc::test

namespace seqloc::test {
namespace {

// `seqloc bench ros` (the node on a master of its own, a short synthetic stream): its JSON,
// written by nlohmann::json, is read by Python's json with the members in their order.
TEST(BenchRos, ItsJsonIsReadByPythonsJson) {
  TempDir dir;
  ASSERT_EQ(run_seqloc("synth --out d --seed 5 --traversals day,rain --frames 40", dir).code, 0);
  ASSERT_EQ(run_seqloc("build-map --config " + kConfig + " --drive day=d/day --out map", dir).code, 0);
  const CommandRun b = run_seqloc(
      "bench ros --map map --query d/rain --config " + kConfig + " --frames 20 --json r.json", dir);
  ASSERT_EQ(b.code, 0) << b.out;
  std::ofstream(dir.file("check.py")) << R"(import json

def no_constant(c):
    raise ValueError(c + " is not JSON")

with open("r.json") as f:
    j = json.load(f, parse_constant=no_constant)
assert list(j) == ["suite", "machine", "node", "images", "rate_hz", "achieved_rate_hz", "queue_size",
                   "sent", "answered", "dropped", "dropped_before_queue", "latency_ms", "localize_ms",
                   "added_ms", "targets"], list(j)
assert j["suite"] == "ros" and j["sent"] == 20 and isinstance(j["sent"], int)
assert j["answered"] + j["dropped"] <= j["sent"]
for k in ("latency_ms", "localize_ms", "added_ms"):
    assert list(j[k]) == ["median", "p95", "p99"], (k, list(j[k]))
    assert j[k]["median"] <= j[k]["p95"] <= j[k]["p99"], k
assert list(j["targets"]) == ["added_median_ms_at_most_1", "no_drops"]
assert all(isinstance(v, bool) for v in j["targets"].values())
assert j["machine"]["hardware_threads"] >= 1
print("ok")
)";
  const std::string cmd = "cd '" + dir.path().string() + "' && /usr/bin/python3 check.py > py.txt 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << slurp(dir.file("py.txt"));
  EXPECT_EQ(slurp(dir.file("py.txt")), "ok\n");
}

}  // namespace
}  // namespace seqloc::test
