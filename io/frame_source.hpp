#pragma once
// The one frame source: where the frames of a drive or a query stream come from, for
// build-map / map add (maps/build.cpp) and localize, eval, calibrate and FAB-MAP (engine's
// query streams). A source is an image folder (natural order), a text list of image paths,
// a video file (is_video_file: one list of extensions everywhere), "-" (image paths on
// standard input, one per line, so another process can feed a live camera), "camera:N"
// (OpenCV capture device N), or a recording a registered reader claims (a ROS bag topic,
// io/recorded_drive.hpp). Descriptor files (.npy) are not images: engine's query streams
// take them; what needs a map or a describer is above io/.
#include <cstddef>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"
#include "io/recorded_drive.hpp"

namespace seqloc {

struct QueryFrame {
  std::size_t index = 0;         // 0-based position in the stream
  std::size_t source_index = 0;  // number in its source: list position, video frame,
                                 // message number on a recording's topic, descriptor row
  std::string name;  // image path, "video:frame", "camera:N:frame", "drive.bag:/topic#N" or
                     // "file.npy:row"
  cv::Mat image;     // empty when the stream is of descriptors (or, from next_batch, when
                     // the frame could not be read: then `problem` says why)
  const DescriptorMatrix* descriptors = nullptr;  // descriptor streams: the matrix
  std::size_t row = 0;                            // ... and the row
  std::string problem;  // next_batch only: the FrameError of a frame that could not be read
};

// A frame of the stream that cannot be read (missing, empty, corrupt, too large): the stream
// has moved past it, so the next call to next() gives the frame after it.
class FrameError : public Error {
 public:
  FrameError(std::size_t index, const std::string& what) : Error(what), index_(index) {}
  std::size_t index() const { return index_; }

 private:
  std::size_t index_;
};

// One image file as a frame: read unchanged (depth and channels as stored) by the one image
// decoder (io/image_file.hpp); a missing, non-regular, undecodable or empty file is a
// FrameError naming it.
cv::Mat read_frame_image(std::size_t index, const std::string& path);

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame; false at the end. Throws FrameError on an unreadable frame, naming it
  // (the stream goes on after it); `frame` then has its index, source_index and name. A
  // capture device that gives no frame is retried for a while (kCameraPatience) before the
  // stream ends.
  virtual bool next(QueryFrame& frame) = 0;
  // Up to `n` next frames into `batch` (replacing what it held); 0 at the end. A frame that
  // cannot be read is in the batch with an empty image and `problem` (the FrameError's
  // message). Image files are decoded on all cores; other sources read in order.
  virtual std::size_t next_batch(std::vector<QueryFrame>& batch, std::size_t n);
  // Frames in the stream when known ahead (0 = unknown: video, camera, standard input).
  virtual std::size_t size_hint() const { return 0; }
  // A video: the frames it will give as its header tells (an estimate; 0 = unknown).
  virtual std::size_t estimated_frames() const { return 0; }
  // Frames read from the source so far, kept or not (a video read to its end: its frames).
  virtual std::size_t input_frames() const { return 0; }
  // A video: the container's frame rate (frames a second; 0 = unknown or not a video).
  virtual double frame_rate() const { return 0; }
  virtual bool is_descriptors() const { return false; }
};

// Consecutive empty reads of a capture device (camera:N) before its stream ends, 10 ms apart.
inline constexpr int kCameraPatience = 500;

// The source `spec` names (see the top of this file). `every` keeps every k-th frame of a
// video, camera or recording (1 = all). `in` is read for "-". A recording is read with
// `recorded` (its `every` replaced by `every`). Refused, naming `spec`: a path that does not
// exist, is not a folder or regular file, a .npy file, a bag without ROS, a bad camera:N.
std::unique_ptr<FrameSource> open_frame_source(const std::string& spec, std::istream& in,
                                               std::size_t every = 1,
                                               const RecordedDriveOptions& recorded = {});
// Image files in the given order (frames numbered by position).
std::unique_ptr<FrameSource> open_image_files(std::vector<std::string> paths);
// A video file, every k-th frame (its frames numbered by frame number, named "path:N"),
// through FFmpeg when OpenCV has it; a frame that does not decode is a FrameError.
std::unique_ptr<FrameSource> open_video_file(const std::string& path, std::size_t every = 1);

}  // namespace seqloc
