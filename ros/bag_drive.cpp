#include "ros/bag_drive.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/NavSatFix.h>

#include "io/error.hpp"
#include "maps/positions.hpp"
#include "ros/image_messages.hpp"

namespace fs = std::filesystem;

namespace seqloc::ros1 {

namespace {

constexpr const char* kImage = "sensor_msgs/Image";
constexpr const char* kCompressed = "sensor_msgs/CompressedImage";
constexpr const char* kNavSatFix = "sensor_msgs/NavSatFix";
constexpr const char* kOdometry = "nav_msgs/Odometry";
constexpr const char* kPoseStamped = "geometry_msgs/PoseStamped";

std::string topic_list(const std::map<std::string, std::string>& topics, bool images_only) {
  std::string s;
  for (const auto& [t, type] : topics) {
    if (images_only && type != kImage && type != kCompressed) continue;
    s += (s.empty() ? "" : ", ") + t + " (" + type + ")";
  }
  return s.empty() ? "none" : s;
}

struct PoseSample {
  double t;
  Position p;  // x/y metres, or x = lat, y = lon
};

class BagDrive : public RecordedDrive {
 public:
  BagDrive(const std::string& spec, const RecordedDriveOptions& o) : options_(o) {
    const BagSpec bs = parse_bag_spec(spec);
    std::error_code ec;
    if (!fs::exists(bs.bag, ec)) throw make_error(bs.bag, "no such bag file");
    if (!fs::is_regular_file(bs.bag, ec)) throw make_error(bs.bag, "not a regular file");
    bag_path_ = fs::absolute(bs.bag, ec).lexically_normal().string();
    if (ec) bag_path_ = bs.bag;
    if (options_.every < 1) throw make_error(spec, "--every must be at least 1");
    if (!(options_.min_distance_m >= 0) || !std::isfinite(options_.min_distance_m))
      throw make_error(spec, "--min-distance: expected a finite number of metres >= 0");
    if (options_.min_distance_m > 0 && options_.poses_topic.empty())
      throw make_error(spec, "--min-distance needs positions: give the bag's --poses-topic");
    // Errors name the bag and the topic asked for (the bag alone when none was).
    const std::string asked = bs.topic.empty() ? bs.bag : bs.bag + ":" + bs.topic;
    try {
      bag_.open(bs.bag, rosbag::bagmode::Read);
    } catch (const std::exception& e) {
      throw make_error(asked, std::string("cannot read the bag (") + e.what() +
                                  "): not a ROS 1 bag, or truncated or corrupt (an interrupted "
                                  "recording can be repaired with `rosbag reindex`)");
    }
    std::map<std::string, std::string> topics;
    try {
      rosbag::View all(bag_);
      for (const rosbag::ConnectionInfo* c : all.getConnections()) topics[c->topic] = c->datatype;
    } catch (const std::exception& e) {
      throw make_error(asked, std::string("cannot read the bag's index (") + e.what() + ")");
    }
    topic_ = bs.topic;
    if (topic_.empty()) {
      std::vector<std::string> images;
      for (const auto& [t, type] : topics)
        if (type == kImage || type == kCompressed) images.push_back(t);
      if (images.size() != 1)
        throw make_error(bs.bag,
                         "name the image topic (drive.bag:/topic); the bag's image topics: " +
                             topic_list(topics, true));
      topic_ = images[0];
    }
    where_ = bs.bag + ":" + topic_;
    const auto it = topics.find(topic_);
    if (it == topics.end())
      throw make_error(bs.bag, "the bag has no topic " + topic_ +
                                   "; its image topics: " + topic_list(topics, true));
    if (it->second != kImage && it->second != kCompressed)
      throw make_error(where_,
                       "the topic is " + it->second + ", not " + kImage + " or " + kCompressed);
    compressed_ = it->second == kCompressed;
    if (!options_.poses_topic.empty()) read_poses(bs.bag, topics);
    try {
      view_ = std::make_unique<rosbag::View>(bag_, rosbag::TopicQuery(topic_));
      input_frames_ = view_->size();
      it_ = view_->begin();
    } catch (const std::exception& e) {
      throw make_error(where_,
                       std::string("cannot read the bag (") + e.what() + "): truncated or corrupt");
    }
    if (input_frames_ == 0) throw make_error(where_, "the topic has no messages");
  }

  bool next(RecordedFrame& f) override {
    while (true) {
      if (it_ == view_->end()) return false;
      const std::size_t index = number_++;
      double stamp = 0;
      sensor_msgs::Image::ConstPtr raw;
      sensor_msgs::CompressedImage::ConstPtr comp;
      try {
        const rosbag::MessageInstance& m = *it_;
        if (compressed_) {
          comp = m.instantiate<sensor_msgs::CompressedImage>();
          if (comp) stamp = comp->header.stamp.toSec();
        } else {
          raw = m.instantiate<sensor_msgs::Image>();
          if (raw) stamp = raw->header.stamp.toSec();
        }
        if (stamp == 0) stamp = m.getTime().toSec();
        ++it_;
      } catch (const std::exception& e) {
        throw make_error(where_, "message " + std::to_string(index) + ": cannot read it (" +
                                     e.what() + "): the bag is truncated or corrupt");
      }
      if (!raw && !comp)
        throw make_error(where_,
                         "message " + std::to_string(index) + " is not of the topic's type");
      const Position p = position_at(stamp);
      if (options_.min_distance_m > 0) {
        if (!p.known()) continue;
        const Position m = metric(p);
        if (have_last_ && std::hypot(m.x - last_.x, m.y - last_.y) < options_.min_distance_m)
          continue;
        last_ = m;
        have_last_ = true;
      }
      if (candidates_++ % options_.every != 0) continue;
      f = RecordedFrame{};
      f.index = index;
      f.timestamp = stamp;
      f.position = p;
      f.name = where_ + "#" + std::to_string(index);
      try {
        f.image = compressed_ ? image_from_message(*comp, f.problem)
                              : image_from_message(*raw, f.problem);
      } catch (const UnknownEncoding& e) {
        throw make_error(where_, "message " + std::to_string(index) + ": " + e.what());
      }
      return true;
    }
  }

  std::size_t input_frames() const override { return input_frames_; }
  std::size_t size_hint() const override {
    return options_.min_distance_m > 0 ? 0 : (input_frames_ + options_.every - 1) / options_.every;
  }
  std::string source() const override { return bag_path_ + ":" + topic_; }
  PositionKind position_kind() const override { return position_kind_; }

 private:
  void read_poses(const std::string& bag, const std::map<std::string, std::string>& topics) {
    const std::string& pt = options_.poses_topic;
    const auto it = topics.find(pt);
    if (it == topics.end())
      throw make_error(
          bag, "the bag has no poses topic " + pt + "; its topics: " + topic_list(topics, false));
    const std::string& type = it->second;
    if (type != kNavSatFix && type != kOdometry && type != kPoseStamped)
      throw make_error(bag + ":" + pt, "the poses topic is " + type + ", not " + kNavSatFix + ", " +
                                           kOdometry + " or " + kPoseStamped);
    position_kind_ = type == kNavSatFix ? PositionKind::LatLon : PositionKind::Metric;
    try {
      rosbag::View v(bag_, rosbag::TopicQuery(pt));
      for (const rosbag::MessageInstance& m : v) {
        ros::Time t;
        Position p;
        if (auto fix = m.instantiate<sensor_msgs::NavSatFix>()) {
          if (fix->status.status < sensor_msgs::NavSatStatus::STATUS_FIX) continue;  // no fix
          t = fix->header.stamp;
          p = {fix->latitude, fix->longitude};
        } else if (auto odo = m.instantiate<nav_msgs::Odometry>()) {
          t = odo->header.stamp;
          p = {odo->pose.pose.position.x, odo->pose.pose.position.y};
        } else if (auto ps = m.instantiate<geometry_msgs::PoseStamped>()) {
          t = ps->header.stamp;
          p = {ps->pose.position.x, ps->pose.position.y};
        }
        if (t.isZero()) t = m.getTime();
        if (p.known()) poses_.push_back({t.toSec(), p});
      }
    } catch (const std::exception& e) {
      throw make_error(bag + ":" + pt, std::string("cannot read the poses (") + e.what() +
                                           "): the bag is truncated or corrupt");
    }
    if (poses_.empty())
      throw make_error(bag + ":" + pt, "the poses topic has no usable position (no fix, or NaN)");
    std::stable_sort(poses_.begin(), poses_.end(),
                     [](const PoseSample& a, const PoseSample& b) { return a.t < b.t; });
    if (position_kind_ == PositionKind::LatLon)
      projection_ = std::make_unique<LocalProjection>(poses_[0].p.x, poses_[0].p.y);
  }

  // Linear interpolation between the two poses around `t`. Hand-written rather than
  // maps/positions.hpp's poses_for_frames because frames come one at a time here (that
  // function wants every frame time at once); the rule is the same.
  Position position_at(double t) const {
    if (poses_.empty() || t < poses_.front().t || t > poses_.back().t) return {};
    const auto hi = std::lower_bound(poses_.begin(), poses_.end(), t,
                                     [](const PoseSample& s, double v) { return s.t < v; });
    if (hi->t == t || hi == poses_.begin()) return hi->p;
    const auto lo = hi - 1;
    const double w = (t - lo->t) / (hi->t - lo->t);
    return {lo->p.x + w * (hi->p.x - lo->p.x), lo->p.y + w * (hi->p.y - lo->p.y)};
  }
  Position metric(const Position& p) const {
    return projection_ ? projection_->to_local(p.x, p.y) : p;
  }

  RecordedDriveOptions options_;
  rosbag::Bag bag_;
  std::string bag_path_, topic_, where_;
  bool compressed_ = false;
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  std::size_t input_frames_ = 0, number_ = 0, candidates_ = 0;
  std::vector<PoseSample> poses_;
  PositionKind position_kind_ = PositionKind::None;
  std::unique_ptr<LocalProjection> projection_;
  Position last_;
  bool have_last_ = false;
};

}  // namespace

bool looks_like_bag(const std::string& spec) {
  return spec.find(".bag:") != std::string::npos ||
         (spec.size() > 4 && spec.compare(spec.size() - 4, 4, ".bag") == 0);
}

BagSpec parse_bag_spec(const std::string& spec) {
  const auto k = spec.rfind(".bag:");
  if (k == std::string::npos) return {spec, ""};
  BagSpec s{spec.substr(0, k + 4), spec.substr(k + 5)};
  if (s.topic.empty() || s.topic[0] != '/')
    throw make_error(spec, "expected BAG:/topic (a topic name starts with '/')");
  return s;
}

std::unique_ptr<RecordedDrive> open_bag_drive(const std::string& spec,
                                              const RecordedDriveOptions& options) {
  return std::make_unique<BagDrive>(spec, options);
}

void register_bag_reader() {
  register_recorded_drive_reader({"ROS bag", looks_like_bag, open_bag_drive});
}

}  // namespace seqloc::ros1
