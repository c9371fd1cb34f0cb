#include "engine/query_stream.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "features/error.hpp"
#include "features/image_list.hpp"
#include "features/npy.hpp"

namespace fs = std::filesystem;

namespace seqloc {

namespace {

cv::Mat read_image(const std::string& path) {
  cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw make_error(path, "cannot read image (missing, corrupt or not an image)");
  return img;
}

class ImageListStream : public QueryStream {
 public:
  explicit ImageListStream(std::vector<std::string> paths) : paths_(std::move(paths)) {}
  bool next(QueryFrame& f) override {
    if (pos_ >= paths_.size()) return false;
    f = QueryFrame{};
    f.index = pos_;
    f.name = paths_[pos_];
    f.image = read_image(paths_[pos_]);
    ++pos_;
    return true;
  }
  std::size_t size_hint() const override { return paths_.size(); }

 private:
  std::vector<std::string> paths_;
  std::size_t pos_ = 0;
};

class StdinStream : public QueryStream {
 public:
  explicit StdinStream(std::istream& in) : in_(in) {}
  bool next(QueryFrame& f) override {
    std::string line;
    while (std::getline(in_, line)) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (line.empty()) continue;
      f = QueryFrame{};
      f.index = pos_++;
      f.name = line;
      f.image = read_image(line);
      return true;
    }
    return false;
  }

 private:
  std::istream& in_;
  std::size_t pos_ = 0;
};

class CaptureStream : public QueryStream {
 public:
  CaptureStream(cv::VideoCapture cap, std::string name, std::size_t every)
      : cap_(std::move(cap)), name_(std::move(name)), every_(std::max<std::size_t>(every, 1)) {}
  bool next(QueryFrame& f) override {
    cv::Mat img;
    while (true) {
      if (!cap_.read(img) || img.empty()) return false;
      const std::size_t source = source_++;
      if (source % every_ != 0) continue;
      f = QueryFrame{};
      f.index = pos_++;
      f.name = name_ + ":" + std::to_string(source);
      f.image = img;
      return true;
    }
  }

 private:
  cv::VideoCapture cap_;
  std::string name_;
  std::size_t every_;
  std::size_t source_ = 0, pos_ = 0;
};

class DescriptorStream : public QueryStream {
 public:
  DescriptorStream(DescriptorMatrix m, std::string path)
      : m_(std::move(m)), path_(std::move(path)) {}
  bool next(QueryFrame& f) override {
    if (pos_ >= m_.rows()) return false;
    f = QueryFrame{};
    f.index = pos_;
    f.name = path_ + ":" + std::to_string(pos_);
    f.descriptors = &m_;
    f.row = pos_++;
    return true;
  }
  std::size_t size_hint() const override { return m_.rows(); }
  bool is_descriptors() const override { return true; }

 private:
  DescriptorMatrix m_;
  std::string path_;
  std::size_t pos_ = 0;
};

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace

std::unique_ptr<QueryStream> open_query_stream(const std::string& spec, std::istream& in,
                                               std::size_t every) {
  if (spec == "-") return std::make_unique<StdinStream>(in);
  if (spec.rfind("camera:", 0) == 0) {
    const std::string num = spec.substr(7);
    if (num.empty() || !std::all_of(num.begin(), num.end(), ::isdigit))
      throw make_error(spec, "expected camera:N with N a device number");
    cv::VideoCapture cap(std::stoi(num));
    if (!cap.isOpened()) throw make_error(spec, "cannot open capture device " + num);
    return std::make_unique<CaptureStream>(std::move(cap), spec, every);
  }
  std::error_code ec;
  if (fs::is_directory(spec, ec)) return std::make_unique<ImageListStream>(list_images(spec));
  if (!fs::exists(spec, ec)) throw make_error(spec, "no such folder or file");
  const std::string ext = lower_extension(spec);
  if (ext == ".npy") return std::make_unique<DescriptorStream>(read_npy_descriptors(spec), spec);
  static const char* kVideo[] = {".mp4", ".avi", ".mov", ".mkv", ".webm", ".mpg", ".mpeg", ".m4v"};
  if (std::any_of(std::begin(kVideo), std::end(kVideo), [&](const char* e) { return ext == e; })) {
    cv::VideoCapture cap(spec);
    if (!cap.isOpened()) throw make_error(spec, "cannot open video (unsupported or corrupt)");
    return std::make_unique<CaptureStream>(std::move(cap), spec, every);
  }
  return std::make_unique<ImageListStream>(read_image_list(spec));
}

DescriptorMatrix read_query_drive(const std::string& path, const DescriptorConfig& config,
                                  std::vector<std::string>* images) {
  if (images) images->clear();
  if (path.size() > 4 && path.substr(path.size() - 4) == ".npy") return read_npy_descriptors(path);
  const Describer d(config);
  std::vector<std::string> paths = resolve_images(path);
  DescriptorMatrix m = describe_images(d, paths).descriptors;
  if (images) *images = std::move(paths);
  return m;
}

}  // namespace seqloc
