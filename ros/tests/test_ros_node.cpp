// seqloc_node against a real ROS master (rosmaster --core on 127.0.0.1, a free port, started
// and stopped here): a bag written from Nordland winter images is played into the node with
// `rosbag play`, and its answers - the seqloc_msgs/Match messages, its results file, its final
// path written on shutdown - equal `seqloc localize` on the same frames; a burst of images
// into a queue of one is accounted for (answered + dropped = received, the newest answered);
// ~reset starts a new stream (its files with ~out); ~compressed answers CompressedImage
// messages as their files; ros/launch/seqloc_node.launch starts the node with roslaunch.
//
// One process for all (a process joins one master once), so this is one ctest.
#include <gtest/gtest.h>

#include <signal.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>
#include <seqloc_msgs/Match.h>
#include <std_srvs/Empty.h>

#include "ros/ros_process.hpp"
#include "ros/tests/bag_fixtures.hpp"
#include "runs/results.hpp"

namespace seqloc::test {
namespace {

namespace fs = std::filesystem;
using ros1::ChildProcess;

const std::string kConfig = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

// Everything the tests share: the master, this process as a ROS node, a Nordland map.
struct World {
  std::unique_ptr<TempDir> dir;
  std::unique_ptr<ros1::RosMaster> master;
  std::unique_ptr<::ros::AsyncSpinner> spinner;
  std::string map;
  std::string skip;
};
World& world() {
  static World w;
  return w;
}

class RosEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    World& w = world();
    if (!have_nordland()) {
      w.skip = "../shared/data/nordland_summer_winter not found";
      return;
    }
    w.dir = std::make_unique<TempDir>();
    try {
      w.master = std::make_unique<ros1::RosMaster>(w.dir->file("ros"));
    } catch (const std::exception& e) {
      // (scripts/setup.sh installs ros-core, which has rosmaster)
      w.skip = std::string("cannot start a ROS master (rosmaster of ros-core): ") + e.what();
      return;
    }
    for (const auto& [k, v] : w.master->environment()) setenv(k.c_str(), v.c_str(), 1);
    int argc = 1;
    char name[] = "test_ros_node";
    char* argv[] = {name, nullptr};
    ::ros::init(argc, argv, "seqloc_test", ::ros::init_options::NoSigintHandler);
    ::ros::start();
    w.spinner = std::make_unique<::ros::AsyncSpinner>(2);
    w.spinner->start();
    // The map: all of Nordland summer, with positions 10 m a frame (so the node has ~pose).
    {
      std::ofstream poses(w.dir->file("summer_poses.csv"));
      poses << "frame,x,y\n";
      for (int k = 0; k < 1788; ++k) poses << k << "," << 10 * k << ",0\n";
    }
    const CommandRun r =
        run_seqloc("build-map --config " + kConfig + " --drive summer=" + nordland("summer") +
                       " --poses summer_poses.csv --out map",
                   *w.dir);
    if (r.code != 0) {
      w.skip = "cannot build the map: " + r.out;
      return;
    }
    w.map = w.dir->file("map");
  }
  void TearDown() override {
    World& w = world();
    if (w.spinner) w.spinner->stop();
    if (::ros::isStarted()) ::ros::shutdown();
    w.master.reset();
    w.dir.reset();
  }
};

// Is `node` among the subscribers of `topic` (the master's view)?
bool subscribed(const std::string& topic, const std::string& node) {
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ::ros::this_node::getName();
  if (!::ros::master::execute("getSystemState", args, result, payload, true)) return false;
  XmlRpc::XmlRpcValue& subs = payload[1];
  for (int i = 0; i < subs.size(); ++i) {
    if (static_cast<std::string>(subs[i][0]) != topic) continue;
    for (int j = 0; j < subs[i][1].size(); ++j)
      if (static_cast<std::string>(subs[i][1][j]) == node) return true;
  }
  return false;
}

template <class F>
bool wait_until(F f, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!f()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

// What a test hears from one node.
struct Listener {
  std::mutex m;
  std::vector<seqloc_msgs::Match> matches;
  std::vector<geometry_msgs::PoseStamped> poses;
  std::map<std::string, std::string> diagnostics;  // the latest values of the node's status
  ::ros::Subscriber match_sub, pose_sub, diag_sub;

  explicit Listener(const std::string& node) {
    ::ros::NodeHandle nh;
    match_sub = nh.subscribe<seqloc_msgs::Match>(node + "/match", 100000,
                                                 [this](const seqloc_msgs::Match::ConstPtr& x) {
                                                   std::lock_guard<std::mutex> l(m);
                                                   matches.push_back(*x);
                                                 });
    pose_sub = nh.subscribe<geometry_msgs::PoseStamped>(
        node + "/pose", 100000, [this](const geometry_msgs::PoseStamped::ConstPtr& x) {
          std::lock_guard<std::mutex> l(m);
          poses.push_back(*x);
        });
    diag_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
        "/diagnostics", 100, [this, node](const diagnostic_msgs::DiagnosticArray::ConstPtr& x) {
          for (const auto& s : x->status) {
            if (s.name != node + ": localizer") continue;
            std::lock_guard<std::mutex> l(m);
            for (const auto& kv : s.values) diagnostics[kv.key] = kv.value;
          }
        });
  }
  std::size_t count() {
    std::lock_guard<std::mutex> l(m);
    return matches.size();
  }
  std::string diag(const std::string& key) {
    std::lock_guard<std::mutex> l(m);
    const auto it = diagnostics.find(key);
    return it == diagnostics.end() ? "" : it->second;
  }
};

// The cells of a CSV's rows after its header.
std::vector<std::vector<std::string>> csv_cells(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    rows.emplace_back();
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) rows.back().push_back(cell);
  }
  return rows;
}

ChildProcess start_node(const std::string& name, const std::vector<std::string>& params) {
  std::vector<std::string> argv = {SEQLOC_NODE_BINARY, "__name:=" + name};
  argv.insert(argv.end(), params.begin(), params.end());
  return ChildProcess(argv, world().master->environment(), world().dir->file(name + ".log"));
}

class RosNode : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!world().skip.empty()) GTEST_SKIP() << world().skip;
  }
};

TEST_F(RosNode, ABagPlayedIntoTheNodeIsAnsweredAsSeqlocLocalizeAnswersIt) {
  World& w = world();
  TempDir dir;
  const std::size_t n = 600;
  std::vector<std::string> query = list_images(nordland("winter"));
  query.resize(n);
  {
    std::ofstream list(dir.file("q.txt"));
    for (const auto& p : query) list << p << "\n";
  }
  const double dt = 1.0 / 30;  // a 30 Hz camera
  {
    rosbag::Bag bag(dir.file("q.bag"), rosbag::bagmode::Write);
    write_images(bag, "/camera/image_raw", query, ImageKind::Rgb8, dt);
  }
  const CommandRun ref = run_seqloc(
      "localize --map " + w.map + " --config " + kConfig + " --query q.txt --out ref.csv", dir);
  ASSERT_EQ(ref.code, 0) << ref.out;

  Listener heard("/seqloc_node");
  ChildProcess node =
      start_node("seqloc_node", {"_map:=" + w.map, "_config:=" + kConfig, "_queue_size:=100000",
                                 "_out:=" + dir.file("node.csv"), "image:=/camera/image_raw"});
  ASSERT_TRUE(wait_until(
      [&] {
        return heard.match_sub.getNumPublishers() > 0 &&
               subscribed("/camera/image_raw", "/seqloc_node");
      },
      60))
      << slurp(w.dir->file("seqloc_node.log"));
  // Played 4x faster than recorded (120 Hz); with a queue that holds every image nothing is
  // dropped, so the stream the node sees is the stream localize saw.
  ChildProcess play({"rosbag", "play", "-q", "--wait-for-subscribers", "-d", "0.5", "-r", "4",
                     "--queue", "1000", dir.file("q.bag")},
                    w.master->environment(), dir.file("play.log"));
  int status = 0;
  ASSERT_TRUE(play.wait_for(120000, status)) << "rosbag play did not finish";
  EXPECT_EQ(WEXITSTATUS(status), 0) << slurp(dir.file("play.log"));
  ASSERT_TRUE(wait_until([&] { return heard.count() >= n; }, 60)) << heard.count() << " answers";
  ASSERT_TRUE(wait_until([&] { return heard.diag("answered") == std::to_string(n); }, 5));
  EXPECT_EQ(heard.diag("received"), std::to_string(n));
  EXPECT_EQ(heard.diag("dropped"), "0");
  // Shut down: the node completes its final path.
  EXPECT_EQ(WEXITSTATUS(node.stop(SIGINT, 30000)), 0) << slurp(w.dir->file("seqloc_node.log"));

  EXPECT_EQ(slurp(dir.file("node.csv")), slurp(dir.file("ref.csv")));
  EXPECT_EQ(slurp(dir.file("node.final.csv")), slurp(dir.file("ref.final.csv")));
  const std::vector<ResultRow> rows = read_results(dir.file("ref.csv"));
  ASSERT_EQ(rows.size(), n);
  // (lost, relocalized, evaluations: columns 5, 6, 7 of the CSV)
  const std::vector<std::vector<std::string>> cells = csv_cells(dir.file("ref.csv"));
  ASSERT_EQ(cells.size(), n);
  std::lock_guard<std::mutex> l(heard.m);
  ASSERT_EQ(heard.matches.size(), n);
  std::size_t placed = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const seqloc_msgs::Match& m = heard.matches[k];
    const ResultRow& r = rows[k];
    EXPECT_EQ(m.query, k);
    EXPECT_EQ(m.stream, 0u);
    EXPECT_NEAR(m.header.stamp.toSec(), stamp_of(k, 1000.0, dt).toSec(), 1e-6);
    EXPECT_EQ(m.state, r.real ? "real" : "hidden") << k;
    EXPECT_EQ(m.sequence, r.sequence) << k;
    if (r.real) {
      EXPECT_EQ(m.frame, r.frame) << k;
      ASSERT_TRUE(m.has_position);
      EXPECT_EQ(m.position.x, 10.0 * static_cast<double>(m.frame));
      ++placed;
    } else {
      EXPECT_EQ(m.frame, -1);
    }
    EXPECT_NEAR(m.cost, r.cost, 1e-4 * (1 + std::fabs(r.cost))) << k;
    EXPECT_NEAR(m.confidence, r.confidence, 1e-4) << k;
    EXPECT_GT(m.localize_seconds, 0);
    ASSERT_GE(cells[k].size(), 8u);
    EXPECT_EQ(m.lost, cells[k][5] == "1") << k;
    EXPECT_EQ(m.relocalized, cells[k][6] == "1") << k;
    EXPECT_EQ(std::to_string(m.evaluations), cells[k][7]) << k;
  }
  EXPECT_GT(placed, n / 2);  // Nordland winter against summer: mostly placed
  ASSERT_EQ(heard.poses.size(), placed);
  std::size_t p = 0;
  for (const auto& m : heard.matches) {
    if (!m.has_position) continue;
    EXPECT_EQ(heard.poses[p].header.stamp, m.header.stamp);
    EXPECT_EQ(heard.poses[p].pose.position.x, m.position.x);
    EXPECT_EQ(heard.poses[p].header.frame_id, "map");
    ++p;
  }
}

TEST_F(RosNode, ABurstIntoAQueueOfOneIsAccountedForAndResetStartsANewStream) {
  World& w = world();
  Listener heard("/seqloc_busy");
  TempDir dir;
  ChildProcess node =
      start_node("seqloc_busy", {"_map:=" + w.map, "_config:=" + kConfig, "_queue_size:=1",
                                 "_out:=" + dir.file("busy.csv"), "image:=/busy/image"});
  ::ros::NodeHandle nh;
  ::ros::Publisher pub = nh.advertise<sensor_msgs::Image>("/busy/image", 10000);
  ASSERT_TRUE(wait_until(
      [&] { return pub.getNumSubscribers() > 0 && heard.match_sub.getNumPublishers() > 0; }, 60))
      << slurp(w.dir->file("seqloc_busy.log"));
  std::vector<std::string> images = list_images(nordland("winter"));
  std::vector<sensor_msgs::Image> msgs;
  for (std::size_t k = 0; k < 400; ++k) {
    msgs.push_back(ros1::message_from_image(cv::imread(images[k], cv::IMREAD_UNCHANGED)));
    msgs.back().header.stamp = stamp_of(k);
  }
  // One image first, answered, so the node knows this publisher's sequence numbers (a gap
  // before the first message it hears cannot be seen); then the rest as fast as this
  // process can publish them.
  pub.publish(msgs[0]);
  ASSERT_TRUE(wait_until([&] { return heard.count() == 1; }, 30));
  for (std::size_t k = 1; k < msgs.size(); ++k) pub.publish(msgs[k]);
  // Every image was answered or dropped, none lost unseen (dropped before the node's queue
  // by roscpp, or in it), and the newest was answered.
  auto number = [&](const std::string& key) {
    const std::string v = heard.diag(key);
    return v.empty() ? std::size_t{0} : static_cast<std::size_t>(std::stoul(v));
  };
  ASSERT_TRUE(wait_until(
      [&] {
        return number("answered") + number("dropped") == 400 &&
               heard.count() == number("answered") &&
               number("received") + number("dropped_before_queue") == 400;
      },
      30))
      << "received " << heard.diag("received") << " answered " << heard.diag("answered")
      << " dropped " << heard.diag("dropped") << " (before the queue "
      << heard.diag("dropped_before_queue") << ") heard " << heard.count();
  EXPECT_EQ(number("dropped"), number("dropped_in_queue") + number("dropped_before_queue"));
  {
    std::lock_guard<std::mutex> l(heard.m);
    EXPECT_EQ(heard.matches.back().header.stamp, stamp_of(399));
    for (std::size_t k = 0; k < heard.matches.size(); ++k) EXPECT_EQ(heard.matches[k].query, k);
    for (std::size_t k = 1; k < heard.matches.size(); ++k)
      EXPECT_GT(heard.matches[k].header.stamp, heard.matches[k - 1].header.stamp);
  }
  EXPECT_EQ(heard.diag("queue_size"), "1");
  std::printf(
      "burst of 400 images into a queue of 1: %s answered, %s dropped (%s before the queue)\n",
      heard.diag("answered").c_str(), heard.diag("dropped").c_str(),
      heard.diag("dropped_before_queue").c_str());

  // ~reset: the next images are queries 0, 1, ... of stream 1.
  std_srvs::Empty e;
  ASSERT_TRUE(::ros::service::call("/seqloc_busy/reset", e));
  const std::size_t before = heard.count();
  for (std::size_t k = 0; k < 5; ++k) {
    pub.publish(msgs[k]);
    ASSERT_TRUE(wait_until([&] { return heard.count() == before + k + 1; }, 10));
  }
  {
    std::lock_guard<std::mutex> l(heard.m);
    for (std::size_t k = 0; k < 5; ++k) {
      EXPECT_EQ(heard.matches[before + k].stream, 1u);
      EXPECT_EQ(heard.matches[before + k].query, k);
    }
  }
  // ~out: stream 0's answers and its final path (completed at the reset) in busy.csv and
  // busy.final.csv, stream 1's in busy.1.csv and busy.final.1.csv (completed on shutdown).
  EXPECT_EQ(csv_cells(dir.file("busy.csv")).size(), before);
  EXPECT_FALSE(csv_cells(dir.file("busy.final.csv")).empty());
  EXPECT_EQ(WEXITSTATUS(node.stop(SIGINT, 30000)), 0) << slurp(w.dir->file("seqloc_busy.log"));
  const auto s1 = csv_cells(dir.file("busy.1.csv"));
  ASSERT_EQ(s1.size(), 5u);
  for (std::size_t k = 0; k < 5; ++k) EXPECT_EQ(s1[k][0], std::to_string(k));
  EXPECT_EQ(csv_cells(dir.file("busy.final.1.csv")).size(), 5u);
}

// ~compressed: the node subscribes IMAGE/compressed (image_transport's naming) and answers
// CompressedImage messages (the PNG files' bytes) as seqloc localize answers the files.
TEST_F(RosNode, CompressedImagesAreAnsweredAsTheirFiles) {
  World& w = world();
  TempDir dir;
  const std::size_t n = 60;
  std::vector<std::string> query = list_images(nordland("winter"));
  query = std::vector<std::string>(query.begin() + 300, query.begin() + 300 + n);
  {
    std::ofstream list(dir.file("q.txt"));
    for (const auto& p : query) list << p << "\n";
  }
  const CommandRun ref = run_seqloc(
      "localize --map " + w.map + " --config " + kConfig + " --query q.txt --out ref.csv", dir);
  ASSERT_EQ(ref.code, 0) << ref.out;
  Listener heard("/seqloc_cmp");
  ChildProcess node = start_node(
      "seqloc_cmp", {"_map:=" + w.map, "_config:=" + kConfig, "_queue_size:=1000",
                     "_compressed:=true", "_out:=" + dir.file("node.csv"), "image:=/cmp/image"});
  ::ros::NodeHandle nh;
  ::ros::Publisher pub = nh.advertise<sensor_msgs::CompressedImage>("/cmp/image/compressed", 1000);
  ASSERT_TRUE(wait_until(
      [&] { return pub.getNumSubscribers() > 0 && heard.match_sub.getNumPublishers() > 0; }, 60))
      << slurp(w.dir->file("seqloc_cmp.log"));
  for (std::size_t k = 0; k < n; ++k) {
    sensor_msgs::CompressedImage m;
    m.header.stamp = stamp_of(k);
    m.format = "png";
    const std::string bytes = slurp(query[k]);
    m.data.assign(bytes.begin(), bytes.end());
    pub.publish(m);
  }
  ASSERT_TRUE(wait_until([&] { return heard.count() >= n; }, 60)) << heard.count() << " answers";
  EXPECT_EQ(WEXITSTATUS(node.stop(SIGINT, 30000)), 0) << slurp(w.dir->file("seqloc_cmp.log"));
  EXPECT_EQ(slurp(dir.file("node.csv")), slurp(dir.file("ref.csv")));
  EXPECT_EQ(slurp(dir.file("node.final.csv")), slurp(dir.file("ref.final.csv")));
  std::lock_guard<std::mutex> l(heard.m);
  ASSERT_EQ(heard.matches.size(), n);
  for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(heard.matches[k].header.stamp, stamp_of(k));
}

// ros/launch/seqloc_node.launch with Debian's roslaunch: the node it starts (found in the
// build's ros/ folder, a package named seqloc) answers on the remapped topic.
TEST_F(RosNode, TheLaunchFileStartsTheNodeOnTheCameraTopic) {
  World& w = world();
  Listener heard("/seqloc_launched");
  std::map<std::string, std::string> env = w.master->environment();
  env["ROS_PACKAGE_PATH"] = SEQLOC_ROS_PACKAGE_DIR;
  ChildProcess launch(
      {"roslaunch", std::string(SEQLOC_SOURCE_DIR) + "/ros/launch/seqloc_node.launch",
       "map:=" + w.map, "config:=" + kConfig, "image:=/launch/image", "node_name:=seqloc_launched"},
      env, w.dir->file("roslaunch.log"));
  ::ros::NodeHandle nh;
  ::ros::Publisher pub = nh.advertise<sensor_msgs::Image>("/launch/image", 10);
  ASSERT_TRUE(wait_until(
      [&] { return pub.getNumSubscribers() > 0 && heard.match_sub.getNumPublishers() > 0; }, 60))
      << slurp(w.dir->file("roslaunch.log"));
  const std::vector<std::string> images = list_images(nordland("winter"));
  for (std::size_t k = 0; k < 3; ++k) {
    sensor_msgs::Image m = ros1::message_from_image(cv::imread(images[k], cv::IMREAD_UNCHANGED));
    m.header.stamp = stamp_of(k);
    pub.publish(m);
    ASSERT_TRUE(wait_until([&] { return heard.count() == k + 1; }, 10))
        << slurp(w.dir->file("roslaunch.log"));
  }
  EXPECT_EQ(WEXITSTATUS(launch.stop(SIGINT, 30000)), 0) << slurp(w.dir->file("roslaunch.log"));
  std::lock_guard<std::mutex> l(heard.m);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(heard.matches[k].query, k);
    EXPECT_EQ(heard.matches[k].header.stamp, stamp_of(k));
  }
}

TEST_F(RosNode, AMissingMapStopsTheNodeWithAClearError) {
  ChildProcess node = start_node("seqloc_bad", {"_map:=" + world().dir->file("nomap")});
  int status = 0;
  ASSERT_TRUE(node.wait_for(30000, status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string log = slurp(world().dir->file("seqloc_bad.log"));
  EXPECT_NE(log.find("nomap"), std::string::npos) << log;
}

}  // namespace
}  // namespace seqloc::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new seqloc::test::RosEnvironment);
  return RUN_ALL_TESTS();
}
