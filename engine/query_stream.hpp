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

namespace seqloc {

struct QueryFrame {
  std::size_t index = 0;  // 0-based position in the stream
  std::string name;       // image path, "video:frame", "camera:N:frame" or "row N"
  cv::Mat image;          // empty when the stream is of descriptors
  const DescriptorMatrix* descriptors = nullptr;  // descriptor streams: the matrix
  std::size_t row = 0;                            // ... and the row
};

class QueryStream {
 public:
  virtual ~QueryStream() = default;
  // The next frame; false at the end. Throws seqloc::Error on an unreadable frame,
  // naming it.
  virtual bool next(QueryFrame& frame) = 0;
  // Frames in the stream when known ahead (0 = unknown: video, camera, standard input).
  virtual std::size_t size_hint() const { return 0; }
  virtual bool is_descriptors() const { return false; }
};

// `every` keeps every k-th frame of a video or camera (1 = all). `in` is read for "-".
std::unique_ptr<QueryStream> open_query_stream(const std::string& spec, std::istream& in,
                                               std::size_t every = 1);

// A whole recorded drive as descriptors, for evaluation and calibration: a .npy file is read
// as it is; anything else is a folder or list of images, described with `config` on every
// core (features/describer.hpp). `images` (optional) receives the image paths in order
// (empty for .npy).
DescriptorMatrix read_query_drive(const std::string& path, const DescriptorConfig& config,
                                  std::vector<std::string>* images = nullptr);

}  // namespace seqloc
