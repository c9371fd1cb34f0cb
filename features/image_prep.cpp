#include "features/image_prep.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "io/error.hpp"

namespace seqloc {

namespace {
cv::Mat to_8bit(const cv::Mat& image) {
  if (image.empty()) throw Error("image is empty");
  if (image.depth() == CV_8U) return image;
  if (image.depth() == CV_16U) {
    cv::Mat out;
    image.convertTo(out, CV_8U, 1.0 / 257.0);
    return out;
  }
  throw Error("unsupported image depth (need 8- or 16-bit unsigned)");
}
}  // namespace

cv::Mat to_grey8(const cv::Mat& image) {
  cv::Mat img = to_8bit(image);
  switch (img.channels()) {
    case 1:
      return img;
    case 3: {
      cv::Mat g;
      cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
      return g;
    }
    case 4: {
      cv::Mat g;
      cv::cvtColor(img, g, cv::COLOR_BGRA2GRAY);
      return g;
    }
    default:
      throw Error("unsupported number of image channels: " + std::to_string(img.channels()));
  }
}

cv::Mat to_bgr8(const cv::Mat& image) {
  cv::Mat img = to_8bit(image);
  cv::Mat out;
  switch (img.channels()) {
    case 1:
      cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
      return out;
    case 3:
      return img;
    case 4:
      cv::cvtColor(img, out, cv::COLOR_BGRA2BGR);
      return out;
    default:
      throw Error("unsupported number of image channels: " + std::to_string(img.channels()));
  }
}

cv::Mat resize_bilinear(const cv::Mat& image, cv::Size size) {
  if (image.empty()) throw Error("image is empty");
  if (image.size() == size) return image;
  cv::Mat out;
  cv::resize(image, out, size, 0, 0, cv::INTER_LINEAR);
  return out;
}

double invariant_alpha_from_wavelengths(double lambda_r, double lambda_g, double lambda_b) {
  if (!(lambda_r > 0 && lambda_g > 0 && lambda_b > 0))
    throw Error("peak wavelengths must be positive");
  const double br = lambda_b / lambda_r;
  if (std::abs(1.0 - br) < 1e-12) throw Error("peak wavelengths of blue and red must differ");
  return (lambda_b / lambda_g - br) / (1.0 - br);
}

ChannelSpec ChannelSpec::green() {
  ChannelSpec s;
  s.type = Type::Green;
  return s;
}

ChannelSpec ChannelSpec::invariant(double alpha, double gain) {
  return log_weights(-(1.0 - alpha), 1.0, -alpha, gain);
}

ChannelSpec ChannelSpec::log_weights(double w_r, double w_g, double w_b, double gain) {
  if (!std::isfinite(w_r) || !std::isfinite(w_g) || !std::isfinite(w_b))
    throw Error("channel weights must be finite numbers");
  if (!(gain > 0) || !std::isfinite(gain)) throw Error("channel gain must be a positive number");
  ChannelSpec s;
  s.type = Type::LogChromaticity;
  s.w_r = w_r;
  s.w_g = w_g;
  s.w_b = w_b;
  s.gain = gain;
  return s;
}

namespace {
std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  // Shortest form that reads back to the same double.
  for (int prec = 1; prec <= 17; ++prec) {
    char b2[64];
    std::snprintf(b2, sizeof b2, "%.*g", prec, v);
    if (std::strtod(b2, nullptr) == v) return b2;
  }
  return buf;
}

double parse_number(const std::string& s, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw Error("channel '" + text + "': '" + s + "' is not a number");
  return v;
}

std::vector<double> parse_numbers(const std::string& list, const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(parse_number(item, text));
  return out;
}
}  // namespace

std::string ChannelSpec::name() const {
  switch (type) {
    case Type::Grey:
      return "grey";
    case Type::Green:
      return "green";
    case Type::LogChromaticity: {
      std::string s = "log:" + number(w_r) + "," + number(w_g) + "," + number(w_b);
      if (gain != 64.0) s += "@" + number(gain);
      return s;
    }
  }
  return "?";
}

bool ChannelSpec::operator==(const ChannelSpec& o) const {
  if (type != o.type) return false;
  if (type != Type::LogChromaticity) return true;
  return w_r == o.w_r && w_g == o.w_g && w_b == o.w_b && gain == o.gain;
}

ChannelSpec parse_channel(const std::string& text) {
  if (text == "grey" || text == "gray") return ChannelSpec::grey();
  if (text == "green") return ChannelSpec::green();
  std::string body = text;
  double gain = 64.0;
  const auto at = body.find('@');
  if (at != std::string::npos) {
    gain = parse_number(body.substr(at + 1), text);
    body = body.substr(0, at);
  }
  if (body.rfind("ii:wl=", 0) == 0) {
    auto wl = parse_numbers(body.substr(6), text);
    if (wl.size() != 3) throw Error("channel '" + text + "': need three peak wavelengths R,G,B");
    return ChannelSpec::invariant(invariant_alpha_from_wavelengths(wl[0], wl[1], wl[2]), gain);
  }
  if (body.rfind("ii:", 0) == 0) {
    const double alpha = parse_number(body.substr(3), text);
    if (!(alpha >= 0 && alpha <= 1)) throw Error("channel '" + text + "': alpha must be in [0, 1]");
    return ChannelSpec::invariant(alpha, gain);
  }
  if (body.rfind("log:", 0) == 0) {
    auto w = parse_numbers(body.substr(4), text);
    if (w.size() != 3) throw Error("channel '" + text + "': need three weights R,G,B");
    return ChannelSpec::log_weights(w[0], w[1], w[2], gain);
  }
  throw Error("unknown channel '" + text +
              "' (expected grey, green, ii:<alpha>, ii:wl=<R>,<G>,<B> or log:<wR>,<wG>,<wB>)");
}

cv::Mat make_channel(const cv::Mat& image, const ChannelSpec& spec) {
  switch (spec.type) {
    case ChannelSpec::Type::Grey:
      return to_grey8(image);
    case ChannelSpec::Type::Green: {
      cv::Mat img = to_8bit(image);
      if (img.channels() == 1) return img;
      cv::Mat g;
      cv::extractChannel(img, g, 1);
      return g;
    }
    case ChannelSpec::Type::LogChromaticity: {
      cv::Mat img = to_8bit(image);
      if (img.channels() < 3)
        throw Error("channel " + spec.name() + " needs a colour image, got a grey one");
      // One lookup table per channel: log((v + 1) / 256) * weight, summed per pixel.
      float lut_b[256], lut_g[256], lut_r[256];
      for (int v = 0; v < 256; ++v) {
        const float l = static_cast<float>(std::log((v + 1) / 256.0));
        lut_b[v] = static_cast<float>(spec.w_b) * l;
        lut_g[v] = static_cast<float>(spec.w_g) * l;
        lut_r[v] = static_cast<float>(spec.w_r) * l;
      }
      const float gain = static_cast<float>(spec.gain);
      const int cn = img.channels();
      cv::Mat out(img.size(), CV_8UC1);
      for (int y = 0; y < img.rows; ++y) {
        const unsigned char* p = img.ptr<unsigned char>(y);
        unsigned char* o = out.ptr<unsigned char>(y);
        for (int x = 0; x < img.cols; ++x, p += cn) {
          const float f = lut_b[p[0]] + lut_g[p[1]] + lut_r[p[2]];
          o[x] = cv::saturate_cast<unsigned char>(128.0f + gain * f);
        }
      }
      return out;
    }
  }
  throw Error("unknown channel type");
}

cv::Mat illumination_invariant(const cv::Mat& bgr, double alpha, double gain) {
  return make_channel(bgr, ChannelSpec::invariant(alpha, gain));
}

cv::Mat patch_normalise(const cv::Mat& grey, int patch) {
  if (grey.empty()) throw Error("image is empty");
  if (grey.channels() != 1) throw Error("patch normalisation needs a single-channel image");
  if (patch < 1) throw Error("patch size must be at least 1");
  cv::Mat f;
  grey.convertTo(f, CV_32F);
  for (int y0 = 0; y0 < f.rows; y0 += patch) {
    for (int x0 = 0; x0 < f.cols; x0 += patch) {
      cv::Mat block =
          f(cv::Rect(x0, y0, std::min(patch, f.cols - x0), std::min(patch, f.rows - y0)));
      cv::Scalar mean, stddev;
      cv::meanStdDev(block, mean, stddev);
      if (stddev[0] < 1e-6) {
        block.setTo(0.0f);
      } else {
        block.convertTo(block, CV_32F, 1.0 / stddev[0], -mean[0] / stddev[0]);
      }
    }
  }
  return f;
}

}  // namespace seqloc
