#pragma once
// Recorded drives that another library reads (a ROS 1 bag topic: ros/bag_drive.hpp), as a
// stream of decoded frames with their time stamps and positions. io/ knows no ROS: a reader
// registers itself here (the `seqloc` program registers the bag reader when it is built
// with ROS), and the frame source (io/frame_source.hpp), build-map / map add (maps/) and the
// query streams of engine/ ask the registry whether a drive path is one of its recordings.
// Describing a whole recording is maps/recorded_drive.hpp's.
//
// In a map such a drive is a SourceKind::Video sequence: `video` is the recording
// ("/abs/drive.bag:/camera/image_raw"), a frame's index its message number on the topic,
// its timestamp the message's header stamp (seconds).
#include <cmath>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "io/position.hpp"

namespace seqloc {

// Which frames of a recording to keep, and where positions come from.
struct RecordedDriveOptions {
  std::size_t every = 1;      // keep every k-th frame (of those the distance rule keeps)
  double min_distance_m = 0;  // > 0: a frame only when the position moved this far (metres)
                              // from the last kept one (needs positions)
  std::string poses_topic;    // the recording's position topic; empty = none
};

struct RecordedFrame {
  std::size_t index = 0;            // message number on the topic (0-based)
  double timestamp = std::nan("");  // seconds
  Position position;                // !known(): none at this time
  cv::Mat image;                    // empty when it could not be decoded ...
  std::string problem;              // ... and then why
  std::string name;                 // "drive.bag:/topic#index", for messages
};

class RecordedDrive {
 public:
  virtual ~RecordedDrive() = default;
  // The next kept frame; false at the end. A recording that breaks off (truncated,
  // corrupt) or a frame of an encoding the reader does not know throws seqloc::Error
  // naming the recording and the topic; a frame whose bytes do not decode comes back with
  // an empty image and `problem` set.
  virtual bool next(RecordedFrame& frame) = 0;
  // Frames the recording has on its topic before any is dropped (rows a pose file may name).
  virtual std::size_t input_frames() const = 0;
  // Frames next() will give when known (0 = unknown).
  virtual std::size_t size_hint() const { return 0; }
  // What the map records as the sequence's source, e.g. "/abs/drive.bag:/camera/image_raw".
  virtual std::string source() const = 0;
  // Metric or LatLon when the frames carry positions (LatLon: x = lat, y = lon degrees),
  // None otherwise.
  virtual PositionKind position_kind() const { return PositionKind::None; }
};

struct RecordedDriveReader {
  std::string name;                                // "ROS bag"
  std::function<bool(const std::string&)> claims;  // is this drive path one of ours?
  std::function<std::unique_ptr<RecordedDrive>(const std::string&, const RecordedDriveOptions&)>
      open;
};

// Adds a reader (the last one registered under a name replaces it).
void register_recorded_drive_reader(RecordedDriveReader reader);
// The reader claiming `path`, or nullptr.
const RecordedDriveReader* find_recorded_drive_reader(const std::string& path);
// A path that looks like a ROS bag ("X.bag" or "X.bag:/topic") when no reader claims it:
// the error to give ("... this seqloc was built without ROS"), else "".
std::string unclaimed_recording_problem(const std::string& path);

}  // namespace seqloc
