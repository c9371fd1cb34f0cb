#pragma once
// Where query frames come from: an image folder (natural order), a text list of image
// paths, a video file, "-" (image paths on standard input, one per line, so another
// process can feed a live camera), "camera:N" (OpenCV capture device N), or a .npy file of
// descriptors computed elsewhere.
#include <cstddef>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "features/describer.hpp"
#include "features/descriptor_matrix.hpp"
#include "features/error.hpp"
#include "maps/recorded_drive.hpp"

namespace seqloc {

struct QueryFrame {
  std::size_t index = 0;  // 0-based position in the stream
  std::string name;       // image path, "video:frame", "camera:N:frame" or "row N"
  cv::Mat image;          // empty when the stream is of descriptors
  const DescriptorMatrix* descriptors = nullptr;  // descriptor streams: the matrix
  std::size_t row = 0;                            // ... and the row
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

// One image file as a query frame: read unchanged (depth and channels as stored); a missing,
// non-regular, undecodable or empty file is a FrameError naming it.
cv::Mat read_frame_image(std::size_t index, const std::string& path);

class QueryStream {
 public:
  virtual ~QueryStream() = default;
  // The next frame; false at the end. Throws FrameError on an unreadable frame, naming it
  // (the stream goes on after it). A capture device that gives no frame is retried for a
  // while (kCameraPatience) before the stream ends.
  virtual bool next(QueryFrame& frame) = 0;
  // Frames in the stream when known ahead (0 = unknown: video, camera, standard input).
  virtual std::size_t size_hint() const { return 0; }
  virtual bool is_descriptors() const { return false; }
};

// Consecutive empty reads of a capture device (camera:N) before its stream ends, 10 ms apart.
inline constexpr int kCameraPatience = 500;

// `every` keeps every k-th frame of a video, camera or recording (1 = all). `in` is read for
// "-". A recording a registered reader claims (a ROS bag topic, "drive.bag:/camera/image_raw",
// maps/recorded_drive.hpp) is read with `recorded` (its `every` is replaced by `every`).
std::unique_ptr<QueryStream> open_query_stream(const std::string& spec, std::istream& in,
                                               std::size_t every = 1,
                                               const RecordedDriveOptions& recorded = {});

// A whole recorded drive as descriptors, for evaluation and calibration: a .npy file is read
// as it is; anything else is a folder or list of images, described with `config` on every
// core (features/describer.hpp). `images` (optional) receives the image paths in order
// (empty for .npy; "drive.bag:/topic#N" for a recording, read with `recorded`).
DescriptorMatrix read_query_drive(const std::string& path, const DescriptorConfig& config,
                                  std::vector<std::string>* images = nullptr,
                                  const RecordedDriveOptions& recorded = {});

}  // namespace seqloc
