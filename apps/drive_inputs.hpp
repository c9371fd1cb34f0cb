#pragma once
// What `seqloc eval` and `seqloc calibrate` both start from: the localizer config (or the
// built-in defaults), the map, and a recorded query drive as descriptors.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "engine/localizer_config.hpp"
#include "engine/query_stream.hpp"
#include "maps/map_io.hpp"

namespace seqloc::app {

struct DriveInputs {
  LocalizerConfig config;
  Map map;
  DescriptorMatrix queries;
  std::vector<std::string> query_images;  // empty when the drive is a .npy
};

// Options for a query drive that is a ROS bag topic (drive.bag:/topic).
inline void add_recording_options(CLI::App* cmd, RecordedDriveOptions& o) {
  cmd->add_option("--every", o.every, "Bag or video query: keep every k-th frame (default 1)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--poses-topic", o.poses_topic,
                  "Bag query: the bag's topic of positions (for --min-distance)");
  cmd->add_option("--min-distance", o.min_distance_m,
                  "Bag query with positions: keep a frame only this many metres after the last")
      ->check(CLI::NonNegativeNumber);
}

inline DriveInputs load_drive_inputs(const std::string& config, const std::string& map,
                                     const std::string& query, bool verify_checksums,
                                     const RecordedDriveOptions& recorded = {}) {
  // (Assigned, not initialised by ?:, which gcc 12 misreads as maybe-uninitialised.)
  LocalizerConfig cfg;
  if (!config.empty()) cfg = load_localizer_config(config);
  LoadMapOptions opt;
  opt.verify_checksums = verify_checksums;
  Map m = load_map(map, opt);
  std::printf("reading %s ...\n", query.c_str());
  std::vector<std::string> images;
  DescriptorMatrix q = read_query_drive(query, cfg.descriptor, &images, recorded);
  return {std::move(cfg), std::move(m), std::move(q), std::move(images)};
}

}  // namespace seqloc::app
