#pragma once
// What `seqloc eval` and `seqloc calibrate` both start from: the localizer config (or the
// built-in defaults), the map, and a recorded query drive as descriptors.
#include <cstdio>
#include <string>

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

inline DriveInputs load_drive_inputs(const std::string& config, const std::string& map,
                                     const std::string& query, bool verify_checksums) {
  // (Assigned, not initialised by ?:, which gcc 12 misreads as maybe-uninitialised.)
  LocalizerConfig cfg;
  if (!config.empty()) cfg = load_localizer_config(config);
  LoadMapOptions opt;
  opt.verify_checksums = verify_checksums;
  Map m = load_map(map, opt);
  std::printf("reading %s ...\n", query.c_str());
  std::vector<std::string> images;
  DescriptorMatrix q = read_query_drive(query, cfg.descriptor, &images);
  return {std::move(cfg), std::move(m), std::move(q), std::move(images)};
}

}  // namespace seqloc::app
