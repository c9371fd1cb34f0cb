#include "engine/query_stream.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <functional>
#include <sstream>

#include <opencv2/core/utility.hpp>

#include "io/error.hpp"
#include "io/image_list.hpp"
#include "io/npy.hpp"

namespace fs = std::filesystem;

namespace seqloc {

namespace {

class DescriptorStream : public FrameSource {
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

// The frames of a map sequence, by source number, from a source that is read in order (a
// video, a recording): next() reads on to the frame of the next row.
class SequenceFramesStream : public FrameSource {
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
class SequenceImagesStream : public FrameSource {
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

}  // namespace

std::unique_ptr<FrameSource> open_query_stream(const std::string& spec, std::istream& in,
                                               std::size_t every,
                                               const RecordedDriveOptions& recorded) {
  // A regular .npy file is a stream of descriptors; everything else is the frame source's
  // (which refuses what is neither images, a video, a camera nor a recording, naming it).
  std::error_code ec;
  if (spec != "-" && spec.rfind("camera:", 0) != 0 && lower_extension(spec) == ".npy" &&
      !find_recorded_drive_reader(spec) && unclaimed_recording_problem(spec).empty() &&
      fs::is_regular_file(spec, ec))
    return std::make_unique<DescriptorStream>(read_npy_descriptors(spec), spec);
  return open_frame_source(spec, in, every, recorded);
}

std::unique_ptr<FrameSource> open_sequence_frames(const Sequence& s) {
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
      std::shared_ptr<FrameSource> video = open_video_file(source);
      return std::make_unique<SequenceFramesStream>(s, source, [video](RecordedFrame& r) {
        QueryFrame f;
        try {
          if (!video->next(f)) return false;
          r.image = std::move(f.image);
        } catch (const FrameError&) {
          r.problem = "cannot decode the frame";
        }
        r.index = f.source_index;
        r.name = f.name;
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
DescriptorMatrix describe_stream(const Describer& d, FrameSource& stream, const std::string& path,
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
