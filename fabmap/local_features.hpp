#pragma once
// Local features for bag-of-words methods (FAB-MAP, issue 7): keypoints and descriptors of
// one 8-bit single-channel image with OpenCV's main modules (this Debian build has no
// SURF). KAZE and AKAZE (with the KAZE descriptor) give 64 floats per keypoint, ORB 32
// bytes (256 bits). Images of the real data are tiny (Nordland 64x32), so the image is
// upscaled by `upscale` (bilinear) before detection.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace seqloc {

enum class LocalFeatureType { Kaze, Akaze, Orb };
std::string to_string(LocalFeatureType type);
// "kaze", "akaze", "orb"; anything else throws naming `where`.
LocalFeatureType parse_local_feature_type(const std::string& text, const std::string& where);
// ORB's descriptors are binary (compared by Hamming), KAZE / AKAZE float (L2).
bool is_binary(LocalFeatureType type);
// Bytes (binary) or floats per descriptor row: 32 for ORB, 64 for KAZE / AKAZE.
int descriptor_length(LocalFeatureType type);

struct LocalFeatureConfig {
  LocalFeatureType type = LocalFeatureType::Kaze;
  double upscale = 2.0;  // image scale factor before detection (> 0)
  // Detector threshold: KAZE / AKAZE response threshold, ORB's FAST threshold (whole
  // number). Lower = more keypoints.
  double threshold = 0.001;
  int max_features = 500;  // the strongest this many are kept (0 = all)
  void validate(const std::string& where) const;
};

// Descriptors of one 8-bit single-channel image, one row per keypoint: CV_32F x 64 (KAZE,
// AKAZE) or CV_8U x 32 (ORB); 0 rows when nothing is detected. Keypoints (in upscaled
// pixels) in `keypoints` when given. Deterministic: the same image and config give the same
// rows in the same order (keypoints sorted by response, ties by position).
cv::Mat compute_local_descriptors(const cv::Mat& channel8, const LocalFeatureConfig& config,
                                  std::vector<cv::KeyPoint>* keypoints = nullptr);

}  // namespace seqloc
