#include "io/frame_source.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "io/error.hpp"
#include "io/image_file.hpp"
#include "io/image_list.hpp"
#include "io/parallel.hpp"

namespace fs = std::filesystem;

namespace seqloc {

cv::Mat read_frame_image(std::size_t index, const std::string& path) {
  try {
    return read_image_file(path);
  } catch (const Error& e) {
    throw FrameError(index, e.what());
  }
}

std::size_t FrameSource::next_batch(std::vector<QueryFrame>& batch, std::size_t n) {
  batch.clear();
  while (batch.size() < n) {
    QueryFrame f;
    try {
      if (!next(f)) break;
    } catch (const FrameError& e) {
      f.image.release();
      f.problem = e.what();
    }
    batch.push_back(std::move(f));
  }
  return batch.size();
}

namespace {

class ImageListSource : public FrameSource {
 public:
  explicit ImageListSource(std::vector<std::string> paths) : paths_(std::move(paths)) {}
  bool next(QueryFrame& f) override {
    if (pos_ >= paths_.size()) return false;
    f = QueryFrame{};
    f.index = pos_;
    f.source_index = pos_;
    f.name = paths_[pos_];
    ++pos_;
    f.image = read_frame_image(f.index, f.name);
    return true;
  }
  // The batch's files decoded on all cores (each on its own: the frames do not depend on
  // the number of threads).
  std::size_t next_batch(std::vector<QueryFrame>& batch, std::size_t n) override {
    const std::size_t k = std::min(n, paths_.size() - pos_);
    batch.clear();
    batch.resize(k);
    parallel_for_index(k, [&](std::size_t i) {
      QueryFrame& f = batch[i];
      f.index = f.source_index = pos_ + i;
      f.name = paths_[pos_ + i];
      try {
        f.image = read_frame_image(f.index, f.name);
      } catch (const std::exception& e) {  // a FrameError, or e.g. out of memory
        f.problem = e.what();
      }
    });
    pos_ += k;
    return k;
  }
  std::size_t size_hint() const override { return paths_.size(); }
  std::size_t input_frames() const override { return pos_; }

 private:
  std::vector<std::string> paths_;
  std::size_t pos_ = 0;
};

class StdinSource : public FrameSource {
 public:
  explicit StdinSource(std::istream& in) : in_(in) {}
  bool next(QueryFrame& f) override {
    std::string line;
    while (std::getline(in_, line)) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
      if (line.empty()) continue;
      f = QueryFrame{};
      f.index = f.source_index = pos_++;
      f.name = line;
      f.image = read_frame_image(f.index, line);
      return true;
    }
    return false;
  }
  std::size_t input_frames() const override { return pos_; }

 private:
  std::istream& in_;
  std::size_t pos_ = 0;
};

// A capture device: a frame it does not give is retried (kCameraPatience) before the end.
class CameraSource : public FrameSource {
 public:
  CameraSource(cv::VideoCapture cap, std::string name, std::size_t every)
      : cap_(std::move(cap)), name_(std::move(name)), every_(std::max<std::size_t>(every, 1)) {}
  bool next(QueryFrame& f) override {
    cv::Mat img;
    int misses = 0;
    while (true) {
      if (!cap_.read(img) || img.empty()) {
        if (++misses >= kCameraPatience) return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      misses = 0;
      const std::size_t source = source_++;
      if (source % every_ != 0) continue;
      f = QueryFrame{};
      f.index = pos_++;
      f.source_index = source;
      f.name = name_ + ":" + std::to_string(source);
      f.image = img;
      return true;
    }
  }
  std::size_t input_frames() const override { return source_; }

 private:
  cv::VideoCapture cap_;
  std::string name_;
  std::size_t every_;
  std::size_t source_ = 0, pos_ = 0;
};

// A video file, read to its end: every frame is grabbed, the kept ones decoded; a kept
// frame that does not decode is a FrameError (its number is taken, the video goes on).
class VideoSource : public FrameSource {
 public:
  VideoSource(const std::string& path, std::size_t every)
      : name_(path), every_(std::max<std::size_t>(every, 1)) {
    // FFmpeg reads every common container; asking for it directly also keeps OpenCV from
    // trying (and logging about) GStreamer and image-sequence backends first.
    if (cv::videoio_registry::hasBackend(cv::CAP_FFMPEG))
      cap_.open(path, cv::CAP_FFMPEG);
    else
      cap_.open(path);
    if (!cap_.isOpened()) throw make_error(path, "cannot open video (unsupported or corrupt)");
    fps_ = cap_.get(cv::CAP_PROP_FPS);
    const double count = cap_.get(cv::CAP_PROP_FRAME_COUNT);
    if (count > 0)
      estimated_ = static_cast<std::size_t>(std::ceil(count / static_cast<double>(every_)));
  }
  bool next(QueryFrame& f) override {
    while (cap_.grab()) {
      const std::size_t source = frames_++;
      if (source % every_ != 0) continue;
      f = QueryFrame{};
      f.index = pos_++;
      f.source_index = source;
      f.name = name_ + ":" + std::to_string(source);
      cv::Mat img;
      if (!cap_.retrieve(img) || img.empty())
        throw FrameError(f.index, f.name + ": cannot decode the frame");
      f.image = img.clone();  // the backend may reuse its buffer
      return true;
    }
    return false;
  }
  std::size_t estimated_frames() const override { return estimated_; }
  std::size_t input_frames() const override { return frames_; }
  double frame_rate() const override { return fps_; }

 private:
  cv::VideoCapture cap_;
  std::string name_;
  std::size_t every_;
  double fps_ = 0;
  std::size_t estimated_ = 0;
  std::size_t frames_ = 0, pos_ = 0;
};

// A recording's kept frames; a frame that does not decode is a FrameError (the stream goes on).
class RecordedSource : public FrameSource {
 public:
  explicit RecordedSource(std::unique_ptr<RecordedDrive> drive) : drive_(std::move(drive)) {}
  bool next(QueryFrame& f) override {
    RecordedFrame r;
    if (!drive_->next(r)) return false;
    f = QueryFrame{};
    f.index = pos_++;
    f.source_index = r.index;
    f.name = r.name;
    if (r.image.empty()) throw FrameError(f.index, r.name + ": " + r.problem);
    f.image = std::move(r.image);
    return true;
  }
  std::size_t size_hint() const override { return drive_->size_hint(); }
  std::size_t input_frames() const override { return drive_->input_frames(); }

 private:
  std::unique_ptr<RecordedDrive> drive_;
  std::size_t pos_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> open_image_files(std::vector<std::string> paths) {
  return std::make_unique<ImageListSource>(std::move(paths));
}

std::unique_ptr<FrameSource> open_video_file(const std::string& path, std::size_t every) {
  return std::make_unique<VideoSource>(path, every);
}

std::unique_ptr<FrameSource> open_frame_source(const std::string& spec, std::istream& in,
                                               std::size_t every,
                                               const RecordedDriveOptions& recorded) {
  if (spec == "-") return std::make_unique<StdinSource>(in);
  if (const RecordedDriveReader* reader = find_recorded_drive_reader(spec)) {
    RecordedDriveOptions o = recorded;
    o.every = std::max<std::size_t>(every, 1);
    return std::make_unique<RecordedSource>(reader->open(spec, o));
  }
  if (const std::string why = unclaimed_recording_problem(spec); !why.empty())
    throw make_error(spec, why);
  if (spec.rfind("camera:", 0) == 0) {
    const std::string num = spec.substr(7);
    if (num.empty() || !std::all_of(num.begin(), num.end(), ::isdigit))
      throw make_error(spec, "expected camera:N with N a device number");
    cv::VideoCapture cap(std::stoi(num));
    if (!cap.isOpened()) throw make_error(spec, "cannot open capture device " + num);
    return std::make_unique<CameraSource>(std::move(cap), spec, every);
  }
  std::error_code ec;
  if (fs::is_directory(spec, ec)) return open_image_files(list_images(spec));
  if (!fs::exists(spec, ec)) throw make_error(spec, "no such folder or file");
  if (!fs::is_regular_file(spec, ec))
    throw make_error(spec,
                     "not a regular file (a FIFO or device is not a query stream; use - "
                     "for paths on standard input)");
  if (lower_extension(spec) == ".npy")
    throw make_error(spec, "a descriptor file (.npy), not images or a video");
  if (is_video_file(spec)) return open_video_file(spec, every);
  return open_image_files(read_image_list(spec));
}

}  // namespace seqloc
