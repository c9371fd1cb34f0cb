#include "fabmap/local_features.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "io/error.hpp"

namespace seqloc {

std::string to_string(LocalFeatureType type) {
  switch (type) {
    case LocalFeatureType::Kaze:
      return "kaze";
    case LocalFeatureType::Akaze:
      return "akaze";
    case LocalFeatureType::Orb:
      return "orb";
  }
  return "?";
}

LocalFeatureType parse_local_feature_type(const std::string& text, const std::string& where) {
  if (text == "kaze") return LocalFeatureType::Kaze;
  if (text == "akaze") return LocalFeatureType::Akaze;
  if (text == "orb") return LocalFeatureType::Orb;
  throw make_error(where, "unknown local feature type '" + text + "' (known: kaze, akaze, orb)");
}

bool is_binary(LocalFeatureType type) { return type == LocalFeatureType::Orb; }
int descriptor_length(LocalFeatureType type) { return is_binary(type) ? 32 : 64; }

void LocalFeatureConfig::validate(const std::string& where) const {
  if (!(upscale > 0) || !std::isfinite(upscale) || upscale > 16)
    throw make_error(where + ".upscale", "must be a number in (0, 16]");
  if (!(threshold > 0) || !std::isfinite(threshold))
    throw make_error(where + ".threshold", "must be a positive number");
  if (type == LocalFeatureType::Orb && (threshold != std::floor(threshold) || threshold > 255))
    throw make_error(where + ".threshold", "ORB's FAST threshold must be a whole number 1..255");
  if (max_features < 0) throw make_error(where + ".max_features", "must be >= 0");
}

cv::Mat compute_local_descriptors(const cv::Mat& channel8, const LocalFeatureConfig& config,
                                  std::vector<cv::KeyPoint>* keypoints_out) {
  if (channel8.empty() || channel8.type() != CV_8UC1)
    throw make_error("local features", "expected a non-empty 8-bit single-channel image");
  cv::Mat image = channel8;
  if (config.upscale != 1.0)
    cv::resize(channel8, image, cv::Size(), config.upscale, config.upscale, cv::INTER_LINEAR);

  cv::Ptr<cv::Feature2D> detector;
  switch (config.type) {
    case LocalFeatureType::Kaze:
      detector = cv::KAZE::create(false, false, static_cast<float>(config.threshold));
      break;
    case LocalFeatureType::Akaze:
      detector =
          cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_KAZE, 0, 3, static_cast<float>(config.threshold));
      break;
    case LocalFeatureType::Orb: {
      // Small images: a small edge threshold and patch so keypoints near the border survive.
      const int n = config.max_features > 0 ? config.max_features : 100000;
      detector = cv::ORB::create(n, 1.2f, 8, 15, 0, 2, cv::ORB::HARRIS_SCORE, 15,
                                 static_cast<int>(config.threshold));
      break;
    }
  }
  std::vector<cv::KeyPoint> kps;
  detector->detect(image, kps);
  // Strongest first, ties by position: a fixed order whatever the detector's own order.
  std::stable_sort(kps.begin(), kps.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    if (a.response != b.response) return a.response > b.response;
    if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
    return a.pt.x < b.pt.x;
  });
  if (config.max_features > 0 && kps.size() > static_cast<std::size_t>(config.max_features))
    kps.resize(static_cast<std::size_t>(config.max_features));
  cv::Mat desc;
  if (!kps.empty()) detector->compute(image, kps, desc);
  if (desc.empty()) {
    desc = cv::Mat(0, descriptor_length(config.type), is_binary(config.type) ? CV_8U : CV_32F);
    kps.clear();
  }
  if (keypoints_out) *keypoints_out = std::move(kps);
  return desc;
}

}  // namespace seqloc
