#pragma once
// Recorded drives (a ROS 1 bag topic: ros/bag_drive.hpp) described for a map: the readers,
// their frames and their registry are io/recorded_drive.hpp's (the frame source opens them
// too); here a whole recording is described on all cores, keeping each frame's time stamp
// and position.
#include <cmath>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "features/describer.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/recorded_drive.hpp"
#include "maps/map.hpp"

namespace seqloc {

// A whole recorded drive described on all cores, in batches (memory: one batch of images).
struct DescribedRecording {
  DescriptorMatrix descriptors;       // one row per frame kept
  std::vector<RecordedFrame> frames;  // the kept frames, images released
  std::vector<BadImage> skipped;      // frames that could not be decoded or described
  std::size_t input_frames = 0;
};
DescribedRecording describe_recording(
    const Describer& describer, RecordedDrive& drive,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace seqloc
