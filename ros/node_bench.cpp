#include "ros/node_bench.hpp"

#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <mutex>
#include <thread>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/ros.h>
#include <seqloc_msgs/Match.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.hpp"
#include "ros/image_messages.hpp"
#include "ros/ros_process.hpp"

namespace seqloc::ros1 {

namespace {

template <class F>
bool wait_until(F f, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!f()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace

NodeBenchResult run_node_bench(const NodeBenchOptions& o) {
  if (o.images.empty()) throw Error("bench ros: no query images");
  if (!(o.rate_hz > 0)) throw Error("bench ros: --rate must be > 0");
  if (!(o.scale > 0) || o.scale > 64) throw Error("bench ros: --scale must be in (0, 64]");
  RosMaster master(o.work_dir + "/ros");
  for (const auto& [k, v] : master.environment()) setenv(k.c_str(), v.c_str(), 1);
  if (!::ros::isInitialized()) {
    int argc = 1;
    char name[] = "seqloc_bench";
    char* argv[] = {name, nullptr};
    ::ros::init(argc, argv, "seqloc_bench", ::ros::init_options::NoSigintHandler);
  }
  ::ros::start();
  ::ros::AsyncSpinner spinner(1);
  spinner.start();

  // The messages, made before the clock starts.
  std::vector<sensor_msgs::Image> msgs;
  for (std::size_t k = 0; k < std::min(o.images.size(), o.frames); ++k) {
    cv::Mat img = cv::imread(o.images[k], cv::IMREAD_UNCHANGED);
    if (img.empty()) throw make_error(o.images[k], "cannot read the image");
    if (o.scale != 1) cv::resize(img, img, cv::Size(), o.scale, o.scale, cv::INTER_LINEAR);
    msgs.push_back(message_from_image(img));
  }
  NodeBenchResult res;
  res.image_size = std::to_string(msgs[0].width) + "x" + std::to_string(msgs[0].height);

  std::mutex m;
  std::map<std::string, std::string> diag;
  ::ros::NodeHandle nh;
  ::ros::Subscriber match_sub = nh.subscribe<seqloc_msgs::Match>(
      "/seqloc_node/match", 10000,
      [&](const seqloc_msgs::Match::ConstPtr& x) {
        const double now = ::ros::WallTime::now().toSec();
        std::lock_guard<std::mutex> l(m);
        ++res.answered;
        if (!std::isfinite(x->localize_seconds)) {
          ++res.failed;
          return;
        }
        const double latency = (now - x->header.stamp.toSec()) * 1e3;
        res.latency_ms.push_back(latency);
        res.localize_ms.push_back(x->localize_seconds * 1e3);
        res.added_ms.push_back(latency - x->localize_seconds * 1e3);
        res.query.push_back(x->query);
      },
      ::ros::VoidConstPtr(), ::ros::TransportHints().tcpNoDelay());
  ::ros::Subscriber diag_sub = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 100, [&](const diagnostic_msgs::DiagnosticArray::ConstPtr& x) {
        for (const auto& s : x->status) {
          if (s.name != "/seqloc_node: localizer") continue;
          std::lock_guard<std::mutex> l(m);
          for (const auto& kv : s.values) diag[kv.key] = kv.value;
        }
      });
  ::ros::Publisher pub = nh.advertise<sensor_msgs::Image>("/bench/image", 100);
  std::vector<std::string> argv = {o.node_binary, "__name:=seqloc_node", "_map:=" + o.map,
                                   "_queue_size:=" + std::to_string(o.queue_size),
                                   "image:=/bench/image"};
  if (!o.config.empty()) argv.push_back("_config:=" + o.config);
  ChildProcess node(argv, master.environment(), o.work_dir + "/seqloc_node.log");
  if (!wait_until([&] { return pub.getNumSubscribers() > 0 && match_sub.getNumPublishers() > 0; },
                  120))
    throw make_error(o.work_dir + "/seqloc_node.log", "seqloc_node did not connect within 120 s");

  const auto period = std::chrono::duration<double>(1.0 / o.rate_hz);
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < o.frames; ++k) {
    std::this_thread::sleep_until(start +
                                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      period * static_cast<double>(k)));
    sensor_msgs::Image& msg = msgs[k % msgs.size()];
    msg.header.stamp = ::ros::Time(::ros::WallTime::now().toSec());
    pub.publish(msg);
    ++res.sent;
  }
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  res.achieved_rate_hz = secs > 0 ? static_cast<double>(res.sent - 1) / secs : 0;
  auto number = [&](const char* key) -> std::size_t {
    std::lock_guard<std::mutex> l(m);
    const auto it = diag.find(key);
    return it == diag.end() ? 0 : static_cast<std::size_t>(std::stoul(it->second));
  };
  // The node's account settles within a diagnostics period or two.
  wait_until([&] { return number("answered") + number("dropped") >= res.sent; }, 10);
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  res.dropped = number("dropped");
  res.dropped_before_queue = number("dropped_before_queue");
  node.stop(SIGINT, 10000);
  spinner.stop();
  ::ros::shutdown();
  std::lock_guard<std::mutex> l(m);
  return res;
}

}  // namespace seqloc::ros1
