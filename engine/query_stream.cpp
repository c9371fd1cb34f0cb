#include "engine/query_stream.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "features/error.hpp"
#include "features/image_list.hpp"
#include "features/npy.hpp"

namespace fs = std::filesystem;

namespace seqloc {

cv::Mat read_frame_image(std::size_t index, const std::string& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw FrameError(index, path + ": no such file");
  if (!fs::is_regular_file(st)) throw FrameError(index, path + ": not a regular file");
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    // OpenCV refuses images over its size limit (CV_IO_MAX_IMAGE_PIXELS) by throwing.
    throw FrameError(index, path + ": cannot decode the image (" + std::string(e.err) + ")");
  }
  if (img.empty())
    throw FrameError(index, path + ": cannot read image (empty, corrupt or not an image)");
  return img;
}

namespace {

class ImageListStream : public QueryStream {
 public:
  explicit ImageListStream(std::vector<std::string> paths) : paths_(std::move(paths)) {}
  bool next(QueryFrame& f) override {
    if (pos_ >= paths_.size()) return false;
    f = QueryFrame{};
    f.index = pos_;
    f.name = paths_[pos_];
    ++pos_;
    f.image = read_frame_image(f.index, f.name);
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
      f.image = read_frame_image(f.index, line);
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
  CaptureStream(cv::VideoCapture cap, std::string name, std::size_t every, bool device)
      : cap_(std::move(cap)),
        name_(std::move(name)),
        every_(std::max<std::size_t>(every, 1)),
        device_(device) {}
  bool next(QueryFrame& f) override {
    cv::Mat img;
    int misses = 0;
    while (true) {
      if (!cap_.read(img) || img.empty()) {
        // A video file ends at its first empty read; a camera may drop frames for a while.
        if (!device_ || ++misses >= kCameraPatience) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      misses = 0;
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
  bool device_;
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

// A recording's kept frames; a frame that does not decode is a FrameError (the stream goes on).
class RecordedStream : public QueryStream {
 public:
  explicit RecordedStream(std::unique_ptr<RecordedDrive> drive) : drive_(std::move(drive)) {}
  bool next(QueryFrame& f) override {
    RecordedFrame r;
    if (!drive_->next(r)) return false;
    f = QueryFrame{};
    f.index = pos_++;
    f.name = r.name;
    if (r.image.empty()) throw FrameError(f.index, r.name + ": " + r.problem);
    f.image = std::move(r.image);
    return true;
  }
  std::size_t size_hint() const override { return drive_->size_hint(); }

 private:
  std::unique_ptr<RecordedDrive> drive_;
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
                                               std::size_t every,
                                               const RecordedDriveOptions& recorded) {
  if (spec == "-") return std::make_unique<StdinStream>(in);
  if (const RecordedDriveReader* reader = find_recorded_drive_reader(spec)) {
    RecordedDriveOptions o = recorded;
    o.every = std::max<std::size_t>(every, 1);
    return std::make_unique<RecordedStream>(reader->open(spec, o));
  }
  if (const std::string why = unclaimed_recording_problem(spec); !why.empty())
    throw make_error(spec, why);
  if (spec.rfind("camera:", 0) == 0) {
    const std::string num = spec.substr(7);
    if (num.empty() || !std::all_of(num.begin(), num.end(), ::isdigit))
      throw make_error(spec, "expected camera:N with N a device number");
    cv::VideoCapture cap(std::stoi(num));
    if (!cap.isOpened()) throw make_error(spec, "cannot open capture device " + num);
    return std::make_unique<CaptureStream>(std::move(cap), spec, every, true);
  }
  std::error_code ec;
  if (fs::is_directory(spec, ec)) return std::make_unique<ImageListStream>(list_images(spec));
  if (!fs::exists(spec, ec)) throw make_error(spec, "no such folder or file");
  if (!fs::is_regular_file(spec, ec))
    throw make_error(spec, "not a regular file (a FIFO or device is not a query stream; use - "
                           "for paths on standard input)");
  const std::string ext = lower_extension(spec);
  if (ext == ".npy") return std::make_unique<DescriptorStream>(read_npy_descriptors(spec), spec);
  if (is_video_file(spec)) {
    cv::VideoCapture cap(spec);
    if (!cap.isOpened()) throw make_error(spec, "cannot open video (unsupported or corrupt)");
    return std::make_unique<CaptureStream>(std::move(cap), spec, every, false);
  }
  return std::make_unique<ImageListStream>(read_image_list(spec));
}

DescriptorMatrix read_query_drive(const std::string& path, const DescriptorConfig& config,
                                  std::vector<std::string>* images,
                                  const RecordedDriveOptions& recorded) {
  if (images) images->clear();
  if (const RecordedDriveReader* reader = find_recorded_drive_reader(path)) {
    const Describer d(config);
    const std::unique_ptr<RecordedDrive> drive = reader->open(path, recorded);
    DescribedRecording got = describe_recording(d, *drive);
    if (!got.skipped.empty()) {
      std::string msg =
          std::to_string(got.skipped.size()) + " frames could not be decoded or described:";
      for (std::size_t k = 0; k < got.skipped.size() && k < 20; ++k)
        msg += "\n  " + got.skipped[k].path + ": " + got.skipped[k].problem;
      throw make_error(path, msg);
    }
    if (got.frames.empty()) throw make_error(path, "the recording has no frames");
    if (images)
      for (const auto& f : got.frames) images->push_back(f.name);
    return std::move(got.descriptors);
  }
  if (const std::string why = unclaimed_recording_problem(path); !why.empty())
    throw make_error(path, why);
  if (path.size() > 4 && path.substr(path.size() - 4) == ".npy") return read_npy_descriptors(path);
  const Describer d(config);
  std::vector<std::string> paths = resolve_images(path);
  DescriptorMatrix m = describe_images(d, paths).descriptors;
  if (images) *images = std::move(paths);
  return m;
}

}  // namespace seqloc
