#include "engine/query_stream.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <sstream>
#include <thread>

#include <opencv2/core/utility.hpp>

#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>

#include "io/error.hpp"
#include "io/image_file.hpp"
#include "io/image_list.hpp"
#include "io/npy.hpp"

namespace fs = std::filesystem;

namespace seqloc {

cv::Mat read_frame_image(std::size_t index, const std::string& path) {
  try {
    return read_image_file(path);
  } catch (const Error& e) {
    throw FrameError(index, e.what());
  }
}

namespace {

class ImageListStream : public QueryStream {
 public:
  explicit ImageListStream(std::vector<std::string> paths) : paths_(std::move(paths)) {}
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
      f.index = f.source_index = pos_++;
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
      f.source_index = source;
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
    f.index = f.source_index = pos_;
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
    f.source_index = r.index;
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

// A video file, through FFmpeg when OpenCV has it (as maps/build.cpp reads a video drive, so
// the frames are those the map was built from).
cv::VideoCapture open_video(const std::string& path) {
  cv::VideoCapture cap;
  if (cv::videoio_registry::hasBackend(cv::CAP_FFMPEG))
    cap.open(path, cv::CAP_FFMPEG);
  else
    cap.open(path);
  if (!cap.isOpened()) throw make_error(path, "cannot open video (unsupported or corrupt)");
  return cap;
}

// The frames of a map sequence, by source number, from a source that is read in order (a
// video, a recording): next() reads on to the frame of the next row.
class SequenceFramesStream : public QueryStream {
 public:
  // read(frame) gives the source's next frame (false at its end; an empty image with a
  // problem for a frame that does not decode).
  using Reader = std::function<bool(RecordedFrame&)>;
  SequenceFramesStream(const Sequence& s, std::string source, Reader read)
      : name_(s.name()), source_(std::move(source)), read_(std::move(read)) {
    wanted_.reserve(s.size());
    for (std::size_t r = 0; r < s.size(); ++r) wanted_.push_back(s.index(r));
  }
  bool next(QueryFrame& f) override {
    if (row_ >= wanted_.size()) return false;
    const std::size_t want = wanted_[row_];
    RecordedFrame r;
    while (true) {
      r = RecordedFrame{};
      if (!read_(r))
        throw make_error("map sequence " + name_,
                         source_ + " ends before frame " + std::to_string(want) +
                             " of the map (changed or truncated since the map was built?)");
      if (r.index == want) break;
      if (r.index > want)
        throw make_error("map sequence " + name_,
                         source_ + " has no frame " + std::to_string(want) + " any more");
    }
    f = QueryFrame{};
    f.index = row_++;
    f.source_index = want;
    f.name = r.name;
    if (r.image.empty()) throw FrameError(f.index, r.name + ": " + r.problem);
    f.image = std::move(r.image);
    return true;
  }
  std::size_t size_hint() const override { return wanted_.size(); }

 private:
  std::string name_, source_;
  Reader read_;
  std::vector<std::size_t> wanted_;
  std::size_t row_ = 0;
};

// A sequence's image files (row order), numbered by its indices.
class SequenceImagesStream : public QueryStream {
 public:
  explicit SequenceImagesStream(const Sequence& s) : s_(s) {}
  bool next(QueryFrame& f) override {
    if (row_ >= s_.size()) return false;
    f = QueryFrame{};
    f.index = row_;
    f.source_index = s_.index(row_);
    f.name = s_.source(row_);
    ++row_;
    f.image = read_frame_image(f.index, f.name);
    return true;
  }
  std::size_t size_hint() const override { return s_.size(); }

 private:
  const Sequence& s_;
  std::size_t row_ = 0;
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
  if (is_video_file(spec))
    return std::make_unique<CaptureStream>(open_video(spec), spec, every, false);
  return std::make_unique<ImageListStream>(read_image_list(spec));
}

std::unique_ptr<QueryStream> open_sequence_frames(const Sequence& s) {
  const std::string where = "map sequence " + s.name();
  switch (s.source_kind()) {
    case SourceKind::Images:
      return std::make_unique<SequenceImagesStream>(s);
    case SourceKind::Video: {
      const std::string& source = s.video();
      if (const RecordedDriveReader* reader = find_recorded_drive_reader(source)) {
        std::shared_ptr<RecordedDrive> drive;
        try {
          drive = reader->open(source, RecordedDriveOptions{});
        } catch (const Error& e) {
          throw make_error(where, e.what());
        }
        return std::make_unique<SequenceFramesStream>(
            s, source, [drive](RecordedFrame& r) { return drive->next(r); });
      }
      if (const std::string why = unclaimed_recording_problem(source); !why.empty())
        throw make_error(where, source + ": " + why);
      std::error_code ec;
      if (!fs::is_regular_file(source, ec))
        throw make_error(where, source + ": the video is gone (no such file)");
      auto cap = std::make_shared<cv::VideoCapture>(open_video(source));
      auto frame = std::make_shared<std::size_t>(0);
      return std::make_unique<SequenceFramesStream>(
          s, source, [cap, frame, source](RecordedFrame& r) {
            if (!cap->grab()) return false;
            r.index = (*frame)++;
            r.name = source + ":" + std::to_string(r.index);
            cv::Mat img;
            if (cap->retrieve(img) && !img.empty())
              r.image = img.clone();  // the backend may reuse its buffer
            else
              r.problem = "cannot decode the frame";
            return true;
          });
    }
    case SourceKind::Descriptors:
      break;
  }
  throw make_error(where, "has no images (the map was built from descriptors only)");
}

namespace {

// Every frame of a stream described in batches of 64 on all cores (each image on its own, so
// the result does not depend on the number of threads). Unreadable frames are listed in
// one error naming `path`.
DescriptorMatrix describe_stream(const Describer& d, QueryStream& stream, const std::string& path,
                                 std::vector<std::string>* names) {
  const DescriptorSpec& spec = d.spec();
  auto empty_like = [&](std::size_t rows) {
    return spec.kind == DescriptorKind::Binary ? DescriptorMatrix::binary(rows, spec.dims)
                                               : DescriptorMatrix::floats(rows, spec.dims);
  };
  std::vector<DescriptorMatrix> parts;
  std::vector<std::string> bad_frames;
  std::vector<QueryFrame> batch;
  std::size_t total = 0;
  auto flush = [&] {
    if (batch.empty()) return;
    DescriptorMatrix m = empty_like(batch.size());
    std::vector<std::string> bad(batch.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(batch.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const auto k = static_cast<std::size_t>(i);
        try {
          d.describe(batch[k].image, m, k);
        } catch (const cv::Exception& e) {
          bad[k] = batch[k].name + ": cannot describe: " + e.err;
        } catch (const std::exception& e) {
          bad[k] = batch[k].name + ": " + e.what();
        }
      }
    });
    for (const auto& b : bad)
      if (!b.empty()) bad_frames.push_back(b);
    parts.push_back(std::move(m));
    total += batch.size();
    batch.clear();
  };
  while (true) {
    QueryFrame f;
    try {
      if (!stream.next(f)) break;
    } catch (const FrameError& e) {
      bad_frames.push_back(e.what());
      continue;
    }
    if (names) names->push_back(f.name);
    batch.push_back(std::move(f));
    if (batch.size() >= 64) flush();
  }
  flush();
  if (!bad_frames.empty()) {
    std::string msg = std::to_string(bad_frames.size()) + " frames could not be read or described:";
    for (std::size_t k = 0; k < bad_frames.size() && k < 20; ++k) msg += "\n  " + bad_frames[k];
    throw make_error(path, msg);
  }
  if (total == 0) throw make_error(path, "the drive has no frames");
  DescriptorMatrix out = empty_like(total);
  std::size_t r = 0;
  for (const auto& p : parts)
    for (std::size_t i = 0; i < p.rows(); ++i, ++r) {
      if (p.is_binary())
        std::memcpy(out.mutable_code(r), p.code(i), p.row_bytes());
      else
        std::memcpy(out.mutable_vec(r), p.vec(i), p.row_bytes());
    }
  return out;
}

}  // namespace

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
  // The options of recordings are refused where they would be ignored.
  std::error_code ec;
  const bool video = is_video_file(path) && fs::is_regular_file(path, ec);
  if (!recorded.poses_topic.empty() || recorded.min_distance_m > 0 ||
      (!video && recorded.every > 1))
    throw make_error(path, std::string("--poses-topic and --min-distance are for recorded drives "
                                       "(a ROS bag), --every for a bag or a video; this is ") +
                               (video ? "a video" : "a folder, list or .npy file"));
  if (path.size() > 4 && path.substr(path.size() - 4) == ".npy") return read_npy_descriptors(path);
  const Describer d(config);
  if (video) {
    std::istringstream no_input;
    const auto stream = open_query_stream(path, no_input, recorded.every, recorded);
    std::vector<std::string> names;
    DescriptorMatrix m = describe_stream(d, *stream, path, &names);
    if (images) *images = std::move(names);
    return m;
  }
  std::vector<std::string> paths = resolve_images(path);
  DescriptorMatrix m = describe_images(d, paths).descriptors;
  if (images) *images = std::move(paths);
  return m;
}

}  // namespace seqloc
