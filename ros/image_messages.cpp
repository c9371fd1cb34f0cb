#include "ros/image_messages.hpp"

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>

#include "io/error.hpp"
#include "io/image_file.hpp"

namespace seqloc::ros1 {

namespace enc = sensor_msgs::image_encodings;

namespace {

// The checks and the target encoding of image_from_message; then `convert(target)` makes the
// image (cv_bridge's copy or share).
template <class Convert>
cv::Mat image_of(const sensor_msgs::Image& msg, std::string& problem, Convert&& convert) {
  problem.clear();
  const std::string& e = msg.encoding;
  int channels = 0, depth = 0;
  try {
    channels = enc::numChannels(e);
    depth = enc::bitDepth(e);
  } catch (const std::exception&) {
    throw UnknownEncoding("encoding '" + e + "' is not an image encoding cv_bridge knows");
  }
  if (enc::isBayer(e) || e == enc::YUV422) channels = 1;  // stored as one 8-bit plane ...
  if (e == enc::YUV422) channels = 2;                     // ... or two (Y, U/V)
  const std::size_t row = static_cast<std::size_t>(msg.width) * static_cast<std::size_t>(channels) *
                          static_cast<std::size_t>(depth / 8);
  if (msg.width == 0 || msg.height == 0) {
    problem = "empty image (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")";
    return {};
  }
  if (msg.step < row || msg.data.size() < static_cast<std::size_t>(msg.step) * msg.height) {
    problem = "image data shorter than its size says (" + std::to_string(msg.data.size()) +
              " bytes for " + std::to_string(msg.height) + " rows of step " +
              std::to_string(msg.step) + ")";
    return {};
  }
  // Colour (and Bayer / YUV) becomes BGR or BGRA of the same depth; grey and plain
  // OpenCV types (8UC1, 16UC1, ...) are kept as they are.
  std::string target;
  if (enc::isColor(e) || enc::isBayer(e) || e == enc::YUV422) {
    const bool alpha = enc::hasAlpha(e);
    target = depth == 16 ? (alpha ? enc::BGRA16 : enc::BGR16) : (alpha ? enc::BGRA8 : enc::BGR8);
  }
  try {
    return convert(target);
  } catch (const cv_bridge::Exception& ex) {
    throw UnknownEncoding("encoding '" + e + "': " + ex.what());
  } catch (const cv::Exception& ex) {
    problem = "cannot convert the image (" + std::string(ex.err) + ")";
    return {};
  }
}

}  // namespace

cv::Mat image_from_message(const sensor_msgs::Image& msg, std::string& problem) {
  return image_of(msg, problem, [&](const std::string& target) {
    return cv_bridge::toCvCopy(msg, target)->image;
  });
}

cv::Mat image_from_message(const sensor_msgs::Image::ConstPtr& msg, std::string& problem) {
  return image_of(*msg, problem, [&](const std::string& target) {
    // (toCvShare copies only when the encoding must change, e.g. rgb8 -> bgr8)
    return cv_bridge::toCvShare(msg, target)->image;
  });
}

cv::Mat image_from_message(const sensor_msgs::CompressedImage& msg, std::string& problem) {
  problem.clear();
  try {
    return decode_image("compressed image (format '" + msg.format + "', " +
                            std::to_string(msg.data.size()) + " bytes)",
                        msg.data.data(), msg.data.size());
  } catch (const Error& ex) {
    problem = std::string("cannot decode the ") + ex.what();
    return {};
  }
}

sensor_msgs::Image message_from_image(const cv::Mat& image) {
  std::string e;
  switch (image.type()) {
    case CV_8UC1:
      e = enc::MONO8;
      break;
    case CV_16UC1:
      e = enc::MONO16;
      break;
    case CV_8UC3:
      e = enc::BGR8;
      break;
    case CV_8UC4:
      e = enc::BGRA8;
      break;
    case CV_16UC3:
      e = enc::BGR16;
      break;
    case CV_16UC4:
      e = enc::BGRA16;
      break;
    default:
      throw Error("an image message of OpenCV type " + std::to_string(image.type()) +
                  ": expected 1, 3 or 4 channels of 8 or 16 bits");
  }
  sensor_msgs::Image msg;
  cv_bridge::CvImage(std_msgs::Header(), e, image).toImageMsg(msg);
  return msg;
}

}  // namespace seqloc::ros1
