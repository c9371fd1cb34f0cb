#pragma once
// The `fabmap:` section of a YAML config (configs/fabmap.yaml documents every key). Read
// strictly (io/yaml_fields.hpp): unknown, missing or mistyped keys are errors.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "fabmap/bags.hpp"
#include "fabmap/chow_liu.hpp"
#include "fabmap/inference.hpp"
#include "fabmap/local_features.hpp"
#include "fabmap/vocabulary.hpp"
#include "features/image_prep.hpp"

namespace seqloc::fabmap {

// One channel of the stack: its image, detector threshold and vocabulary size (paper 002
// trains a separate vocabulary per channel with its own threshold).
struct ChannelConfig {
  ChannelSpec channel;
  double threshold = 0.001;
  std::size_t words = 1000;
};

struct FabMapConfig {
  LocalFeatureConfig features;          // type, upscale, max_features (threshold per channel)
  std::vector<ChannelConfig> channels;  // grey alone, or grey + colour-constant channels
  VocabularyTrainConfig vocabulary;     // words per channel come from `channels`
  ChowLiuOptions tree;
  DetectorModel detector;
  std::size_t new_place_samples = 500;  // training bags sampled as new places (0 = all)
  std::uint64_t new_place_seed = 1;
  double new_place_prior = 0.9;  // p(new place) before the observation
  Grouping grouping;             // size 1, min_count 1 = every frame on its own
  // FAB-MAP's simple motion model (inference.hpp motion_prior): off = every query on its
  // own with a uniform prior over places (the single-image baseline).
  bool motion = false;
  std::size_t motion_window = 2;  // places the vehicle may move forward per query
  double motion_uniform = 0.1;    // share of the prior spread over every place
  void validate(const std::string& where) const;
};

FabMapConfig parse_fabmap_config(const YAML::Node& node, const std::string& where);
// The `fabmap` section of a config file (other sections are ignored; it must be there).
FabMapConfig load_fabmap_config(const std::string& path);
// The same from the file's parsed root (load_yaml_file); `path` names it in messages.
FabMapConfig fabmap_config_from_root(const YAML::Node& root, const std::string& path);

}  // namespace seqloc::fabmap
