#pragma once
// Bags the ROS tests write: images of ../shared/data as sensor_msgs/Image (rgb8, as a camera
// driver gives them) or CompressedImage (the PNG file's bytes), and position topics.
#include <string>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/NavSatFix.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/image_list.hpp"
#include "ros/image_messages.hpp"
#include "tests/test_util.hpp"

namespace seqloc::test {

inline std::string nordland(const std::string& season) {
  return shared_dir() + "/data/nordland_summer_winter/" + season;
}

inline bool have_nordland() {
  std::error_code ec;
  return std::filesystem::is_directory(nordland("summer"), ec) &&
         std::filesystem::is_directory(nordland("winter"), ec);
}

// Message k is stamped t0 + k * dt.
inline ::ros::Time stamp_of(std::size_t k, double t0 = 1000.0, double dt = 0.1) {
  return ::ros::Time(t0 + static_cast<double>(k) * dt);
}

enum class ImageKind { Rgb8, Bgr8, Compressed };

inline void write_images(rosbag::Bag& bag, const std::string& topic,
                         const std::vector<std::string>& paths, ImageKind kind, double dt = 0.1) {
  for (std::size_t k = 0; k < paths.size(); ++k) {
    const ::ros::Time t = stamp_of(k, 1000.0, dt);
    if (kind == ImageKind::Compressed) {
      sensor_msgs::CompressedImage m;
      m.header.stamp = t;
      m.header.seq = static_cast<std::uint32_t>(k);
      m.format = "png";
      const std::string bytes = slurp(paths[k]);
      m.data.assign(bytes.begin(), bytes.end());
      bag.write(topic, t, m);
      continue;
    }
    cv::Mat img = cv::imread(paths[k], cv::IMREAD_UNCHANGED);
    sensor_msgs::Image m = ros1::message_from_image(img);
    if (kind == ImageKind::Rgb8 && img.channels() == 3) {
      cv::Mat rgb;
      cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
      m = ros1::message_from_image(rgb);
      m.encoding = "rgb8";
    }
    m.header.stamp = t;
    m.header.seq = static_cast<std::uint32_t>(k);
    bag.write(topic, t, m);
  }
}

// Positions x = metres_per_frame * k, y = 0 at frame k's stamp (and one more step past the
// last frame), as PoseStamped, Odometry or NavSatFix (lat/lon along a meridian).
enum class PoseKind { PoseStamped, Odometry, NavSatFix };
inline void write_poses(rosbag::Bag& bag, const std::string& topic, std::size_t frames,
                        PoseKind kind, double metres_per_frame, double dt = 0.1) {
  for (std::size_t k = 0; k <= frames; ++k) {
    const ::ros::Time t = stamp_of(k, 1000.0, dt);
    const double x = metres_per_frame * static_cast<double>(k);
    if (kind == PoseKind::PoseStamped) {
      geometry_msgs::PoseStamped m;
      m.header.stamp = t;
      m.header.frame_id = "map";
      m.pose.position.x = x;
      m.pose.orientation.w = 1;
      bag.write(topic, t, m);
    } else if (kind == PoseKind::Odometry) {
      nav_msgs::Odometry m;
      m.header.stamp = t;
      m.pose.pose.position.x = x;
      m.pose.pose.orientation.w = 1;
      bag.write(topic, t, m);
    } else {
      sensor_msgs::NavSatFix m;
      m.header.stamp = t;
      m.status.status = sensor_msgs::NavSatStatus::STATUS_FIX;
      m.latitude = 65.0 + x / 111320.0;  // about 1 m north per 1/111320 degree
      m.longitude = 13.0;
      bag.write(topic, t, m);
    }
  }
}

}  // namespace seqloc::test
