#pragma once
// ROS 1 bags as recorded drives (io/recorded_drive.hpp): "drive.bag:/camera/image_raw"
// names a bag and its image topic (sensor_msgs/Image or sensor_msgs/CompressedImage);
// "drive.bag" alone takes the bag's only image topic. Positions come from a topic of the same
// bag (sensor_msgs/NavSatFix: lat/lon; nav_msgs/Odometry, geometry_msgs/PoseStamped: x/y
// metres), interpolated linearly at each image's header stamp (the bag's receive time when
// the stamp is zero); an image outside the poses' time span has none.
//
// Frame selection: --min-distance D keeps an image only when its position is at least D
// metres from the last image kept by that rule (images without a position are then left out);
// --every k keeps every k-th image of those.
#include <memory>
#include <string>

#include "io/recorded_drive.hpp"

namespace seqloc::ros1 {

struct BagSpec {
  std::string bag;    // the file
  std::string topic;  // empty: the bag's only image topic
};

// true for "X.bag" and "X.bag:/topic".
bool looks_like_bag(const std::string& spec);
BagSpec parse_bag_spec(const std::string& spec);

// Throws seqloc::Error naming the bag (and topic): no such file, not a bag, truncated or
// corrupt, no such topic (listing the bag's image topics), a topic of another type, a poses
// topic without positions.
std::unique_ptr<RecordedDrive> open_bag_drive(const std::string& spec,
                                              const RecordedDriveOptions& options);

// Registers the bag reader with io/recorded_drive.hpp (idempotent).
void register_bag_reader();

}  // namespace seqloc::ros1
