#include "runs/run_picture.hpp"

#include <sys/stat.h>

#include <algorithm>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graph/lazy_search.hpp"
#include "io/error.hpp"

namespace seqloc {

RunPicture::RunPicture(std::size_t columns)
    : columns_(std::max<std::size_t>(columns, 1)),
      width_(std::min(columns_, kCols)),
      grey_(kRows * width_, 255),
      mark_(kRows * width_, 0) {}

void RunPicture::halve() {
  for (std::size_t y = 0; y < kRows / 2; ++y) {
    const std::uint8_t* a = &grey_[2 * y * width_];
    std::copy(a, a + width_, &grey_[y * width_]);
    for (std::size_t x = 0; x < width_; ++x)
      mark_[y * width_ + x] = std::max(mark_[2 * y * width_ + x], mark_[(2 * y + 1) * width_ + x]);
  }
  std::fill(grey_.begin() + static_cast<std::ptrdiff_t>(kRows / 2 * width_), grey_.end(), 255);
  std::fill(mark_.begin() + static_cast<std::ptrdiff_t>(kRows / 2 * width_), mark_.end(), 0);
  stride_ *= 2;
}

void RunPicture::add_query(std::size_t query, const QueryCosts& costs,
                           const std::vector<FrameRef>& explored) {
  while (row_of(query) >= kRows) halve();
  queries_ = std::max(queries_, query + 1);
  const std::size_t y = row_of(query);
  if (query % stride_ == 0) {  // the row's cost shading is its first query's
    std::vector<float> v(width_);
    for (std::size_t x = 0; x < width_; ++x)
      v[x] = costs.cost(0, static_cast<std::uint32_t>(x * columns_ / width_));
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    for (std::size_t x = 0; x < width_; ++x) {
      const double c = *hi > *lo ? 255.0 * (v[x] - *lo) / (*hi - *lo) : 255.0;
      grey_[y * width_ + x] = static_cast<std::uint8_t>(128 + static_cast<unsigned char>(c) / 2);
    }
  }
  for (const FrameRef& f : explored) {
    if (f.sequence != 0) continue;  // other sequences have frame numbers of their own
    const std::size_t x = f.frame * width_ / columns_;
    if (x < width_) mark_[y * width_ + x] = std::max<std::uint8_t>(mark_[y * width_ + x], 1);
  }
}

void RunPicture::add_path(const PathEntry& e) {
  if (e.match.sequence != 0) return;
  while (row_of(e.query) >= kRows) halve();
  const std::size_t x = e.match.frame * width_ / columns_;
  if (x >= width_) return;
  std::uint8_t& m = mark_[row_of(e.query) * width_ + x];
  m = std::max<std::uint8_t>(m, e.real ? 3 : 2);
}

void RunPicture::write(const std::string& path) const {
  const int w = static_cast<int>(width_);
  const int h = static_cast<int>(std::max<std::size_t>(1, (queries_ + stride_ - 1) / stride_));
  cv::Mat img(h, w, CV_8UC3);
  static const cv::Vec3b kMark[] = {{0, 0, 0}, {230, 190, 60}, {220, 120, 0}, {0, 0, 220}};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width_ + static_cast<std::size_t>(x);
      const std::uint8_t g = grey_[i];
      img.at<cv::Vec3b>(y, x) = mark_[i] ? kMark[mark_[i]] : cv::Vec3b(g, g, g);
    }
  // Small matrices are scaled up so that a person can see the cells.
  const int scale = std::max(1, 600 / std::max(w, h));
  if (scale > 1) cv::resize(img, img, cv::Size(w * scale, h * scale), 0, 0, cv::INTER_NEAREST);
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw make_error(path, std::string("cannot write the picture: ") + e.err);
  }
  if (!ok) throw make_error(path, "cannot write the picture");
}

void check_picture_path(const std::string& path) {
  std::string ext;
  const auto dot = path.rfind('.');
  if (dot != std::string::npos && path.find('/', dot) == std::string::npos) ext = path.substr(dot);
  if (ext.empty() || !cv::haveImageWriter(path))
    throw make_error(path, "cannot write a picture of this type (use .png, .jpg, .bmp or .tif)");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw make_error(path, "exists and is not a regular file; refusing to write the picture there");
}

}  // namespace seqloc
