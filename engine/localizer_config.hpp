#pragma once
// The Localizer's one config struct, loaded from YAML in one place. Every key is
// documented in configs/default.yaml; unknown keys and missing keys are errors.
#include <string>

#include <yaml-cpp/yaml.h>

#include "features/describer.hpp"
#include "features/distance.hpp"
#include "graph/search_types.hpp"

namespace seqloc {

struct LocalizerConfig {
  DescriptorConfig descriptor;  // how query images are described (must match the map)
  SearchConfig search = default_search_config();  // the graph search (the default model)
  FloatMetric float_metric = FloatMetric::L2;  // cost of float descriptors
  // The candidate search behind relocalization (hashing/factory.cpp): "auto" chooses by
  // the map (exact for small maps: hashing/auto_index.hpp), "exact" scans every map frame.
  std::string candidate_index = "auto";
};

// The `localizer:` section.
void parse_localizer_section(const YAML::Node& node, const std::string& where,
                             LocalizerConfig& config);
// The checks of the section's values (candidate index, SearchConfig::validate, upper
// bounds), shared with configs made in code; `where` names the section in messages.
void check_localizer_config(const LocalizerConfig& config, const std::string& where);
// A whole config file: `descriptor:` and `localizer:` sections are required; `map:` may
// be present (read by maps/); any other top-level key is an error.
LocalizerConfig load_localizer_config(const std::string& path);
// The same from the file's parsed root (load_yaml_file); `path` names it in messages.
LocalizerConfig localizer_config_from_root(const YAML::Node& root, const std::string& path);

}  // namespace seqloc
