#pragma once
// ROS image messages <-> cv::Mat, the way seqloc reads image files: colour as BGR (or BGRA),
// grey as one channel, depth kept - so a frame from a bag or a topic is described exactly as
// the same image read from a PNG (cv::imread(IMREAD_UNCHANGED)).
#include <string>

#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <opencv2/core.hpp>

namespace seqloc::ros1 {

// Thrown for an encoding cv_bridge does not know (the whole topic is then unreadable).
class UnknownEncoding : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The image; empty with `problem` set when the bytes do not make one (data shorter than
// height * step, a compressed image that does not decode). Throws UnknownEncoding.
cv::Mat image_from_message(const sensor_msgs::Image& msg, std::string& problem);
cv::Mat image_from_message(const sensor_msgs::CompressedImage& msg, std::string& problem);
// The same, but when the message needs no conversion (bgr8, bgra8, mono8, ...) the image
// shares the message's pixels instead of copying them (cv_bridge::toCvShare): it is valid
// while `msg` lives. For the node, whose messages live until answered.
cv::Mat image_from_message(const sensor_msgs::Image::ConstPtr& msg, std::string& problem);

// A BGR / BGRA / grey 8- or 16-bit image as a raw message ("bgr8", "bgra8", "mono8",
// "mono16", ...), for tests, benchmarks and tools that write bags.
sensor_msgs::Image message_from_image(const cv::Mat& image);

}  // namespace seqloc::ros1
