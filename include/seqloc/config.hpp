#pragma once
// seqloc public API: the Localizer's settings as one plain struct. Every field is a key of
// the YAML config (configs/default.yaml documents each one; docs/config-ranges.md gives
// every range). The defaults are the engine's defaults; `load_config` (config_yaml.hpp)
// reads a YAML file into this struct, and nothing in it knows YAML. Checked when a
// Localizer or a map build uses it: a bad value is a seqloc::Error naming the field.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace seqloc::api {

// `descriptor:` - how images are described (must be the map's; only for maps built from
// images: a map of descriptors computed elsewhere takes query descriptors instead).
struct DescriptorSettings {
  std::string method = "ldb";                   // "ldb" | "thumbnail"
  std::vector<std::string> channels = {"grey"};  // "grey", "green", "ii:0.48", "log:a,b,c[@gain]"
  // LDB bits: "even256" (default), "full" (1386), or a selection file (YAML name + bits).
  std::string ldb_bits = "even256";
  // A selection given in code (or read by load_config): when `ldb_selection_bits` is not
  // empty it is used as is, named `ldb_bits`.
  std::vector<std::uint16_t> ldb_selection_bits;
  int thumbnail_width = 64;  // method thumbnail only
  int thumbnail_height = 32;
  int thumbnail_patch = 8;
  bool thumbnail_unit_norm = true;
  int group = 1;  // frames per place descriptor
};

// `localizer:` - the graph search and its candidate index.
struct SearchSettings {
  float non_match_cost = 1.5f;
  // map frames per query: "1/2", "1", "3/2", ...; {"1"} alone is the constant-speed model
  std::vector<std::string> speeds = {"1/4", "1/3", "1/2", "2/3", "4/5", "1",
                                     "5/4", "3/2", "2",   "3",   "4"};
  float speed_change_cost = 10.0f;
  float speed_entry_cost = 3.0f;
  int step_min = 0;
  int step_max = 2;
  float transition_penalty = 12.0f;
  float sigma = 0.0f;
  std::string normalisation = "local_contrast";  // "local_contrast" | "none"
  int normalisation_window = 16;
  float contrast_floor = 1.0f;
  bool contrast_leave_one_out = false;
  bool standout_entry = true;
  std::size_t background_frames = 64;
  int distinct_radius = 20;
  int margin_window = 100;
  float off_map_margin = 5.0f;  // 0: never "no match"
  float confidence_center = 4.0f;
  float confidence_slope = 1.0f;
  float decay = 0.98f;
  float expansion_rate = 0.05f;
  std::size_t max_nodes = 256;
  int hypothesis_radius = 0;
  float switch_cost = 0.0f;
  int lost_window = 5;
  float lost_fraction = 0.8f;
  std::size_t relocalization_candidates = 10;
  float relocalization_cost = 12.0f;
  std::size_t relocalization_interval = 2;
  float relocalization_confidence = 0.9f;  // 0: every relocalization_interval queries
  std::size_t relocalization_trace = 32;
  std::size_t max_lag = 500;
};

struct Config {
  DescriptorSettings descriptor;
  SearchSettings search;
  std::string float_metric = "l2";      // "l2" | "cosine" | "l1": cost of float descriptors
  std::string candidate_index = "auto";  // "auto" (by the map), "exact", "lsh:...", "kdtree:...", "faiss:...", "redis:..."
  double correspondence_radius_m = 25.0;  // `map:` section: building maps by positions
};

// Throws seqloc::Error naming the first bad field ("config: localizer.max_nodes: ...").
void check_config(const Config& config);

}  // namespace seqloc::api
