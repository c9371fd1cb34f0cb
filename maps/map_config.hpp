#pragma once
// The `map:` section of a seqloc YAML config (documented in configs/default.yaml). As for
// every section, a missing key and an unknown key are errors.
#include <string>

#include <yaml-cpp/yaml.h>

namespace seqloc {

struct MapConfig {
  // Frames of two sequences closer than this are candidates for a correspondence
  // (correspondences.hpp: the nearest frame in each other sequence within the radius).
  double correspondence_radius_m = 25.0;
};

// `node` is the map section; `where` names it in messages ("cfg.yaml: map").
MapConfig parse_map_config(const YAML::Node& node, const std::string& where);
// Reads the `map` section of a config file.
MapConfig load_map_config(const std::string& path);
// The same from the file's parsed root (load_yaml_file); `path` names it in messages.
MapConfig map_config_from_root(const YAML::Node& root, const std::string& path);

}  // namespace seqloc
