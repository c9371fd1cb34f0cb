// seqloc_node: online place recognition inside a ROS 1 system. Loads a map and a config,
// answers every image of its `image` topic (remap it: image:=/camera/image_raw; with
// ~compressed, image/compressed as sensor_msgs/CompressedImage) on ~match (seqloc_msgs/Match)
// and, when the map has positions and the answer is a place with one, on ~pose
// (geometry_msgs/PoseStamped). Images wait in a queue of ~queue_size (default 1): when the
// Localizer falls behind the oldest is dropped and counted; the counts go to /diagnostics
// (diagnostic_msgs/DiagnosticArray, once a second: received, answered, failed, dropped =
// dropped_in_queue + dropped_before_queue, the latter from gaps in the header sequence numbers).
// ~reset (std_srvs/Empty) ends the stream and starts a new one. With ~out the answers are written
// as `seqloc localize --out` writes them, and the final path to ~final (default OUT.final.csv),
// completed on shutdown.
//
// Parameters: ~map (required), ~config (YAML; default: the built-in defaults), ~queue_size,
// ~compressed, ~frame_id (default "map"), ~out, ~final, ~no_verify (skip the map's checksums).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <seqloc_msgs/Match.h>
#include <std_srvs/Empty.h>
#include <boost/make_shared.hpp>

#include "engine/localizer.hpp"
#include "engine/localizer_config.hpp"
#include "io/error.hpp"
#include "maps/map_io.hpp"
#include "ros/image_messages.hpp"
#include "ros/node_core.hpp"
#include "runs/online_run.hpp"

namespace {

using seqloc::ros1::LatestQueue;

struct Item {
  sensor_msgs::Image::ConstPtr raw;
  sensor_msgs::CompressedImage::ConstPtr compressed;
};

std::string with_suffix(const std::string& path, const std::string& suffix) {
  const auto dot = path.rfind(".csv");
  if (dot != std::string::npos && dot + 4 == path.size())
    return path.substr(0, dot) + suffix + ".csv";
  return path + suffix;
}

class Node {
 public:
  Node(ros::NodeHandle& nh, ros::NodeHandle& pnh) {
    std::string map_path, config_path;
    if (!pnh.getParam("map", map_path) || map_path.empty())
      throw seqloc::Error("the parameter ~map (a map directory) is required");
    pnh.getParam("config", config_path);
    int queue_size = 1;
    pnh.getParam("queue_size", queue_size);
    if (queue_size < 1) throw seqloc::Error("~queue_size must be at least 1");
    bool compressed = false, no_verify = false;
    pnh.getParam("compressed", compressed);
    pnh.getParam("no_verify", no_verify);
    pnh.getParam("frame_id", frame_id_);
    pnh.getParam("out", out_);
    pnh.getParam("final", final_);
    if (!out_.empty() && final_.empty()) final_ = with_suffix(out_, ".final");
    if (out_.empty() && !final_.empty())
      throw seqloc::Error("~final needs ~out (the online answers)");

    if (!config_path.empty()) config_ = seqloc::load_localizer_config(config_path);
    seqloc::LoadMapOptions lo;
    lo.verify_checksums = !no_verify;
    map_ = std::make_unique<seqloc::Map>(seqloc::load_map(map_path, lo));
    for (const auto& s : map_->sequences()) names_.push_back(s.name());
    queue_ = std::make_unique<LatestQueue<Item>>(static_cast<std::size_t>(queue_size));
    start_stream();

    match_pub_ = pnh.advertise<seqloc_msgs::Match>("match", 100);
    if (map_->position_frame().kind != seqloc::PositionKind::None)
      pose_pub_ = pnh.advertise<geometry_msgs::PoseStamped>("pose", 100);
    diag_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 10);
    reset_srv_ = pnh.advertiseService("reset", &Node::on_reset, this);
    // The images' callbacks go to a queue of their own that the Localizer's thread serves
    // (work()): an image reaches the Localizer straight from roscpp's network thread, not
    // through a spinner thread as well (one thread hand-off less per image, measured with
    // `seqloc bench ros`). The global queue (AsyncSpinner) serves ~reset and the timer.
    // Images that arrive while the Localizer works wait in roscpp's subscription queue, of
    // ~queue_size too (so at most 2 * ~queue_size + 1 images are held); roscpp drops its
    // oldest when it is full, and those drops are counted from the gaps in the publishers'
    // header sequence numbers (roscpp numbers every message it publishes).
    const ros::TransportHints hints = ros::TransportHints().tcpNoDelay();
    ros::SubscribeOptions so;
    if (compressed)
      // image_transport's naming: the compressed stream of IMAGE is IMAGE/compressed, after
      // IMAGE is remapped (image:=/camera/image_raw -> /camera/image_raw/compressed).
      so.initByFullCallbackType<const ros::MessageEvent<sensor_msgs::CompressedImage const>&>(
          nh.resolveName("image") + "/compressed", static_cast<std::uint32_t>(queue_size),
          [this](const ros::MessageEvent<sensor_msgs::CompressedImage const>& e) {
            on_compressed(e);
          });
    else
      so.initByFullCallbackType<const ros::MessageEvent<sensor_msgs::Image const>&>(
          "image", static_cast<std::uint32_t>(queue_size),
          [this](const ros::MessageEvent<sensor_msgs::Image const>& e) { on_raw(e); });
    so.transport_hints = hints;
    so.callback_queue = &image_callbacks_;
    sub_ = nh.subscribe(so);
    diag_timer_ = nh.createWallTimer(ros::WallDuration(1.0),
                                     [this](const ros::WallTimerEvent&) { publish_diagnostics(); });
    ROS_INFO("seqloc_node: map %s (%zu sequences, %zu frames), queue %d, listening on %s",
             map_path.c_str(), map_->sequence_count(), map_->frame_count(), queue_size,
             sub_.getTopic().c_str());
    worker_ = std::thread([this] { work(); });
  }

  // After ros::shutdown: answers what is still queued, then completes the final path.
  void finish() {
    queue_->close();
    wake_worker();
    if (worker_.joinable()) worker_.join();
    end_stream();
    // (stderr: rosconsole is shut down by now)
    std::fprintf(stderr,
                 "seqloc_node: %zu images received, %zu answered, %zu failed, %zu dropped in the "
                 "queue, %zu lost before it\n",
                 queue_->pushed(), answered_.load(), failed_.load(), queue_->dropped(),
                 lost_before_queue_.load());
  }

 private:
  void on_raw(const ros::MessageEvent<sensor_msgs::Image const>& e) {
    count_gap(e.getPublisherName(), e.getMessage()->header.seq);
    queue_->push({e.getMessage(), nullptr});
  }
  void on_compressed(const ros::MessageEvent<sensor_msgs::CompressedImage const>& e) {
    count_gap(e.getPublisherName(), e.getMessage()->header.seq);
    queue_->push({nullptr, e.getMessage()});
  }
  // Messages a publisher sent that never reached the callback (called from one thread at a
  // time: roscpp serialises a subscription's callbacks).
  void count_gap(const std::string& publisher, std::uint32_t seq) {
    const auto it = last_seq_.find(publisher);
    if (it != last_seq_.end() && seq > it->second + 1) lost_before_queue_ += seq - it->second - 1;
    last_seq_[publisher] = seq;
  }

  void start_stream() {
    localizer_ = std::make_unique<seqloc::Localizer>(*map_, config_);
    query_ = 0;
    if (!out_.empty()) {
      const std::string suffix = stream_ == 0 ? "" : "." + std::to_string(stream_);
      run_ = std::make_unique<seqloc::OnlineRun>(with_suffix(out_, suffix),
                                                 with_suffix(final_, suffix), names_);
    }
  }

  void end_stream() {
    if (!localizer_) return;
    std::vector<seqloc::PathEntry> rest = localizer_->finish();
    if (run_) run_->finish(rest);
    run_.reset();
    localizer_.reset();
  }

  bool on_reset(std_srvs::Empty::Request&, std_srvs::Empty::Response&) {
    std::unique_lock<std::mutex> lock(reset_mutex_);
    const std::uint32_t target = stream_ + 1;
    reset_requested_ = true;
    wake_worker();
    reset_done_.wait_for(lock, std::chrono::seconds(30), [&] { return stream_ >= target; });
    return stream_ >= target;
  }

  // A call on the images' callback queue that does nothing but end the worker's wait.
  struct Wake : ros::CallbackInterface {
    CallResult call() override { return Success; }
  };
  void wake_worker() { image_callbacks_.addCallback(boost::make_shared<Wake>()); }

  void work() {
    using Popped = LatestQueue<Item>::Popped;
    while (true) {
      // The callbacks of the images roscpp has received run here and move them into queue_
      // (which drops the oldest when full): with nothing queued, wait for one (or a wake).
      if (queue_->size() == 0)
        image_callbacks_.callAvailable(ros::WallDuration(0.1));
      else
        image_callbacks_.callAvailable();  // (without waiting) what came while answering
      Item it;
      const Popped got = queue_->try_pop(it);
      if (got == Popped::Closed) break;
      {
        std::lock_guard<std::mutex> lock(reset_mutex_);
        if (reset_requested_) {
          end_stream();
          ++stream_;
          start_stream();
          reset_requested_ = false;
          reset_done_.notify_all();
        }
      }
      if (got == Popped::Item) answer(it);
    }
  }

  void answer(const Item& it) {
    const std_msgs::Header& header = it.raw ? it.raw->header : it.compressed->header;
    std::string problem;
    cv::Mat image;
    try {
      // (a raw image shares the message's pixels when it needs no conversion)
      image = it.raw ? seqloc::ros1::image_from_message(it.raw, problem)
                     : seqloc::ros1::image_from_message(*it.compressed, problem);
    } catch (const std::exception& e) {
      problem = e.what();
    }
    seqloc_msgs::Match m;
    seqloc::LocalizeResult r;
    bool ok = false;
    double seconds = 0;
    if (problem.empty()) {
      const auto t0 = std::chrono::steady_clock::now();
      try {
        r = localizer_->localize(image);
        ok = true;
      } catch (const seqloc::Error& e) {
        problem = e.what();
      } catch (const cv::Exception& e) {
        problem = std::string("cannot describe: ") + e.err;
      }
      seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    std::uint64_t q = query_;
    if (ok) {
      std::vector<seqloc::PathEntry> committed = localizer_->take_final_path();
      if (run_) q = run_->answered(r, seconds * 1e6, committed);
      m = seqloc::ros1::match_message(r, *map_, q, stream_, seconds);
      ++answered_;
    } else {
      if (run_) q = run_->failed();
      m = seqloc::ros1::failed_match_message(q, stream_);
      ++failed_;
      ROS_WARN_THROTTLE(1.0, "seqloc_node: image %llu not answered (hidden): %s",
                        static_cast<unsigned long long>(q), problem.c_str());
    }
    query_ = q + 1;
    m.header.stamp = header.stamp;
    m.header.frame_id = frame_id_;
    if (!ros::ok()) return;  // answering what was queued at shutdown: files only
    match_pub_.publish(m);
    if (pose_pub_ && m.has_position) {
      geometry_msgs::PoseStamped p;
      p.header = m.header;
      p.pose.position = m.position;
      p.pose.orientation.w = 1.0;
      pose_pub_.publish(p);
    }
  }

  void publish_diagnostics() {
    diagnostic_msgs::DiagnosticArray a;
    a.header.stamp = ros::Time::now();
    diagnostic_msgs::DiagnosticStatus s;
    s.name = ros::this_node::getName() + ": localizer";
    s.hardware_id = "seqloc";
    const std::size_t dropped = queue_->dropped() + lost_before_queue_.load();
    s.level = dropped > 0 ? diagnostic_msgs::DiagnosticStatus::WARN
                          : diagnostic_msgs::DiagnosticStatus::OK;
    s.message = dropped > 0
                    ? std::to_string(dropped) + " images dropped (the Localizer fell behind)"
                    : "keeping up";
    auto kv = [&](const char* k, std::size_t v) {
      diagnostic_msgs::KeyValue x;
      x.key = k;
      x.value = std::to_string(v);
      s.values.push_back(x);
    };
    kv("received", queue_->pushed());
    kv("answered", answered_.load());
    kv("failed", failed_.load());
    kv("dropped", dropped);
    kv("dropped_in_queue", queue_->dropped());
    kv("dropped_before_queue", lost_before_queue_.load());
    kv("queue_size", queue_->capacity());
    kv("stream", stream_);
    a.status.push_back(s);
    diag_pub_.publish(a);
  }

  seqloc::LocalizerConfig config_;
  std::unique_ptr<seqloc::Map> map_;
  std::vector<std::string> names_;
  std::unique_ptr<seqloc::Localizer> localizer_;
  std::unique_ptr<seqloc::OnlineRun> run_;
  std::unique_ptr<LatestQueue<Item>> queue_;
  std::string frame_id_ = "map", out_, final_;
  std::uint64_t query_ = 0;
  std::atomic<std::size_t> answered_{0}, failed_{0}, lost_before_queue_{0};
  std::map<std::string, std::uint32_t> last_seq_;
  std::mutex reset_mutex_;
  std::condition_variable reset_done_;
  bool reset_requested_ = false;
  std::atomic<std::uint32_t> stream_{0};
  ros::Publisher match_pub_, pose_pub_, diag_pub_;
  ros::CallbackQueue image_callbacks_;  // the images' callbacks, served by worker_
  ros::Subscriber sub_;
  ros::ServiceServer reset_srv_;
  ros::WallTimer diag_timer_;
  std::thread worker_;
};

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "seqloc_node");
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<Node> node;
  try {
    node = std::make_unique<Node>(nh, pnh);
  } catch (const std::exception& e) {
    ROS_FATAL("seqloc_node: %s", e.what());
    std::fprintf(stderr, "seqloc_node: error: %s\n", e.what());
    return 1;
  }
  ros::AsyncSpinner spinner(2);
  spinner.start();
  ros::waitForShutdown();
  spinner.stop();
  try {
    node->finish();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "seqloc_node: error at shutdown: %s\n", e.what());
    return 1;
  }
  return 0;
}
