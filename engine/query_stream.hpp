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
#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"
#include "maps/map.hpp"
#include "maps/recorded_drive.hpp"

namespace seqloc {

struct QueryFrame {
  std::size_t index = 0;         // 0-based position in the stream
  std::size_t source_index = 0;  // number in its source: list position, video frame,
                                 // message number on a recording's topic, descriptor row
  std::string name;       // image path, "video:frame", "camera:N:frame", "drive.bag:/topic#N" or
                          // "file.npy:row"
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

// The images of a map sequence's frames in row order (a row's first frame when the map
// groups frames), read from where the sequence was built: its image files, or the frames
// `index(row)` of its video or of its recording (a ROS bag topic, through the registered
// reader). One frame source for the methods that need a map's images (FAB-MAP). A
// sequence of descriptors only has no images: seqloc::Error naming it. A frame that cannot
// be read is a FrameError naming it (the stream goes on); a source that is gone or changed
// (fewer frames than the map holds) is a seqloc::Error naming the sequence and the source.
std::unique_ptr<QueryStream> open_sequence_frames(const Sequence& sequence);

// A whole recorded drive as descriptors, for evaluation and calibration: a .npy file as it is;
// a folder or list of images, a video or a recording (read with `recorded`) described with
// `config` on all cores, its frames those open_query_stream(path, ..., recorded.every,
// recorded) gives; `images` (optional) gets their names (none for .npy; "video:N";
// "drive.bag:/topic#N"). Options a drive would ignore (--every of a folder, list or .npy;
// --poses-topic / --min-distance of anything but a recording) are refused, naming the drive.
DescriptorMatrix read_query_drive(const std::string& path, const DescriptorConfig& config,
                                  std::vector<std::string>* images = nullptr,
                                  const RecordedDriveOptions& recorded = {});

}  // namespace seqloc
