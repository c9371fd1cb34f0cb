#pragma once
// Building a map from recorded drives, and appending drives to a map.
//
// A drive is a folder of images (natural order: frame2 before frame10), a text list of
// image paths, a video file (every k-th frame), a recording a registered reader claims
// (a ROS bag topic, "drive.bag:/camera/image_raw": io/recorded_drive.hpp; every k-th
// frame, or one per minimum distance), or a .npy of descriptors only. Its
// descriptors are computed with the configured Describer on all cores, or taken from a
// .npy aligned with its frames (assumed to be of the configured descriptor: only their
// kind and size can be checked). Positions come from a pose CSV (positions.hpp) or, when
// image names follow the VPR-methods-evaluation convention "@utm_east@utm_north@...",
// from the names.
//
// With descriptor grouping (group n > 1) a map frame is a group of n consecutive images:
// its index, source, timestamp and position are those of the group's first image.
//
// Everything is computed in memory first and the map is changed only at the end, so a
// failing drive leaves the map as it was (and a failed build writes nothing).
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "features/describer.hpp"
#include "maps/correspondences.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct DriveInput {
  std::string name;            // the sequence name
  std::string condition;       // label, e.g. "winter"; may be empty
  std::string path;            // image folder, image list, video file or descriptors .npy
  std::string poses;           // optional pose CSV
  std::string descriptors;     // optional precomputed descriptors (.npy), one row per frame
  std::size_t video_step = 1;  // video, recording: keep frames 0, k, 2k, ...
  // A recording (a ROS bag, "drive.bag:/topic": io/recorded_drive.hpp) only:
  std::string poses_topic;    // its topic of positions, matched to the images by time stamp
  double min_distance_m = 0;  // > 0: keep a frame only this many metres after the last kept
};

struct BuildProgress {
  std::string drive;
  std::size_t done = 0;
  std::size_t total = 0;  // for a video, an estimate from its header
};

struct BuildOptions {
  CorrespondenceRule correspondences = CorrespondenceRule::Positions;
  double radius_m = 25.0;
  SpatialIndex spatial_index = SpatialIndex::Grid;
  // Default: any unreadable or empty image stops the build with a list of the bad files.
  // With skip_unreadable they are left out and recorded in the sequence (Sequence::skipped).
  bool skip_unreadable = false;
  // Called as frames are described, from worker threads but never two at once.
  std::function<void(const BuildProgress&)> progress;
};

// A new map of the drives (at least one). Sets metadata "created" and "seqloc_version".
Map build_map(const Describer& describer, const std::vector<DriveInput>& drives,
              const BuildOptions& options);

// Appends drives to `map`: the describer's spec must be the map's (else an error naming
// the differing field), names must be new. Correspondences are added between the new
// drives and every sequence; old pairs are kept. Sets metadata "modified". On error the
// map is unchanged.
void append_drives(Map& map, const Describer& describer, const std::vector<DriveInput>& drives,
                   const BuildOptions& options);

// External descriptors (computed elsewhere, e.g. NetVLAD in Python): every drive brings a
// .npy (the drive itself, or DriveInput::descriptors beside its images or video). The map's
// spec is then method "external" with the first file's kind and size - nothing more is
// known, so a Localizer takes query descriptors, not images, for such a map.
Map build_external_map(const std::vector<DriveInput>& drives, const BuildOptions& options);
void append_external_drives(Map& map, const std::vector<DriveInput>& drives,
                            const BuildOptions& options);
DescriptorSpec external_descriptor_spec(DescriptorKind kind, std::size_t dims);

// What kind of input a drive path is ("images", "list", "video", "recorded",
// "descriptors"); throws for a path that does not exist.
std::string drive_input_kind(const std::string& path);

}  // namespace seqloc
