#pragma once
// Image preparation before description: grey conversion, resize, the illumination-
// invariant image of ABLE-M (paper 000, eq. 1-3), the colour-constant channel list of
// paper 002, and SeqSLAM's patch normalisation. Images are OpenCV matrices in OpenCV's
// channel order (B, G, R).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace seqloc {

// 8-bit grey from 8- or 16-bit, 1-, 3- or 4-channel input (BGR(A) weights of OpenCV).
// Throws seqloc::Error on an empty image or another depth.
cv::Mat to_grey8(const cv::Mat& image);
// 8-bit 3-channel BGR from 8- or 16-bit, 1-, 3- or 4-channel input.
cv::Mat to_bgr8(const cv::Mat& image);

cv::Mat resize_bilinear(const cv::Mat& image, cv::Size size);

// alpha of eq. 3 from the camera's peak spectral responses (any unit, e.g. nm).
double invariant_alpha_from_wavelengths(double lambda_r, double lambda_g, double lambda_b);

// A channel the descriptor is computed on: plain grey, the green channel, or a weighted
// log-chromaticity image F = w_r log R + w_g log G + w_b log B.
//   ABLE-M's illumination-invariant image:   w_g = 1, w_b = -alpha, w_r = -(1 - alpha).
//   Paper 002's colour-constant image F = log R2 - alpha log R1 + beta log R3 with the
//   channels numbered by peak response: give the three weights directly.
// How the log image is made (decided here, the papers leave it open):
//   - each 8-bit value v becomes (v + 1) / 256, in (0, 1], so log 0 never occurs and
//     black pixels stay finite;
//   - F is mapped back to 8 bits as clamp(round(128 + gain * F), 0, 255): one fixed,
//     continuous, monotone map (no wrap-around of negative values to white), so the
//     same scene gives the same 8-bit image in every frame. With weights that sum to
//     zero (the invariant image) F does not change when all channels are scaled by one
//     factor, up to 8-bit rounding and clamping.
struct ChannelSpec {
  enum class Type { Grey, Green, LogChromaticity };
  Type type = Type::Grey;
  double w_r = 0, w_g = 0, w_b = 0;  // LogChromaticity only
  double gain = 64.0;                // LogChromaticity only: 8-bit units per log unit

  static ChannelSpec grey() { return {}; }
  static ChannelSpec green();
  static ChannelSpec invariant(double alpha, double gain = 64.0);
  static ChannelSpec log_weights(double w_r, double w_g, double w_b, double gain = 64.0);

  // Canonical text form, also accepted by parse_channel(): "grey", "green",
  // "ii:<alpha>", "ii:<gain>:<alpha>" is not used; "log:<w_r>,<w_g>,<w_b>" and an
  // optional "@<gain>" suffix on either log form.
  std::string name() const;
  bool operator==(const ChannelSpec& o) const;
};

// Parses "grey", "gray", "green", "ii:0.48", "ii:wl=600,530,460" (peak wavelengths
// R, G, B), "log:-0.52,1,-0.48", each log form optionally followed by "@<gain>".
ChannelSpec parse_channel(const std::string& text);

// One 8-bit single-channel image for the spec. Log channels need a colour image
// (throws seqloc::Error on 1-channel input: it would be a flat, useless image).
cv::Mat make_channel(const cv::Mat& image, const ChannelSpec& spec);
// Convenience: the illumination-invariant image of eq. 1 (before any resize).
cv::Mat illumination_invariant(const cv::Mat& bgr, double alpha, double gain = 64.0);

// SeqSLAM patch normalisation: every `patch` x `patch` block (the last ones may be
// smaller) to zero mean and unit standard deviation; a flat block becomes all zeros.
// Returns CV_32F of the input's size.
cv::Mat patch_normalise(const cv::Mat& grey, int patch);

}  // namespace seqloc
