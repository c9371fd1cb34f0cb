#pragma once
// Where query frames come from: io/'s frame source (an image folder, a text list of image
// paths, a video file, "-" for image paths on standard input, "camera:N", a registered
// recording such as a ROS bag topic), or a .npy file of descriptors computed elsewhere; and
// what needs a map or a describer: a map sequence's frames, a whole drive as descriptors.
#include <cstddef>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "features/describer.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"
#include "io/frame_source.hpp"
#include "maps/map.hpp"
#include "maps/recorded_drive.hpp"

namespace seqloc {

// A regular .npy file: its descriptors, one frame a row ("file.npy:row"); anything else:
// open_frame_source(spec, in, every, recorded) (io/frame_source.hpp). `every` keeps every
// k-th frame of a video, camera or recording (1 = all). `in` is read for "-".
std::unique_ptr<FrameSource> open_query_stream(const std::string& spec, std::istream& in,
                                               std::size_t every = 1,
                                               const RecordedDriveOptions& recorded = {});

// The images of a map sequence's frames in row order (a row's first frame when the map
// groups frames), read from where the sequence was built: its image files, or the frames
// `index(row)` of its video or of its recording (a ROS bag topic, through the registered
// reader). One frame source for the methods that need a map's images (FAB-MAP). A
// sequence of descriptors only has no images: seqloc::Error naming it. A frame that cannot
// be read is a FrameError naming it (the stream goes on); a source that is gone or changed
// (fewer frames than the map holds) is a seqloc::Error naming the sequence and the source.
std::unique_ptr<FrameSource> open_sequence_frames(const Sequence& sequence);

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
