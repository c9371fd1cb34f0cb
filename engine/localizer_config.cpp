#include "engine/localizer_config.hpp"

#include <filesystem>
#include <set>

#include "features/descriptor_config.hpp"
#include "hashing/candidate_index.hpp"
#include "io/error.hpp"
#include "io/yaml_fields.hpp"

namespace seqloc {

namespace {

template <typename T>
T get(const YAML::Node& node, const std::string& key, const std::string& where,
      const char* expected) {
  return yaml::scalar<T>(node, key, where, expected);
}

const std::vector<std::string> kLocalizerKeys = {"non_match_cost",
                                                 "speeds",
                                                 "speed_change_cost",
                                                 "speed_entry_cost",
                                                 "step_min",
                                                 "step_max",
                                                 "transition_penalty",
                                                 "sigma",
                                                 "normalisation",
                                                 "normalisation_window",
                                                 "contrast_floor",
                                                 "contrast_leave_one_out",
                                                 "standout_entry",
                                                 "background_frames",
                                                 "distinct_radius",
                                                 "margin_window",
                                                 "off_map_margin",
                                                 "confidence_center",
                                                 "confidence_slope",
                                                 "decay",
                                                 "expansion_rate",
                                                 "max_nodes",
                                                 "hypothesis_radius",
                                                 "switch_cost",
                                                 "lost_window",
                                                 "lost_fraction",
                                                 "relocalization_candidates",
                                                 "relocalization_cost",
                                                 "relocalization_interval",
                                                 "relocalization_confidence",
                                                 "relocalization_trace",
                                                 "max_lag",
                                                 "float_metric",
                                                 "candidate_index"};

}  // namespace

void check_localizer_config(const LocalizerConfig& config, const std::string& where) {
  const SearchConfig& s = config.search;
  try {
    make_candidate_index(config.candidate_index, config.float_metric);
  } catch (const Error& e) {
    throw make_error(where + ".candidate_index", e.what());
  }
  try {
    s.validate();
  } catch (const Error& e) {
    throw make_error(where, e.what());
  }
  // Upper bounds on the sizes the search allocates or scans per query (the lower bounds and
  // the rest are SearchConfig::validate's); docs/config-ranges.md lists every range.
  auto at_most = [&](const char* key, double value, double limit) {
    if (value > limit)
      throw make_error(where + "." + key, std::to_string(static_cast<long long>(value)) +
                                              " is over the limit of " +
                                              std::to_string(static_cast<long long>(limit)));
  };
  at_most("normalisation_window", s.normalisation_window, 100000);
  at_most("max_nodes", static_cast<double>(s.max_nodes), 10'000'000);
  at_most("relocalization_candidates", static_cast<double>(s.relocalization_candidates), 100000);
  at_most("relocalization_interval", static_cast<double>(s.relocalization_interval), 1'000'000'000);
  at_most("max_lag", static_cast<double>(s.max_lag), 1'000'000);
  if (s.step_min < -64 || s.step_max > 64)
    throw make_error(where + ".step_min", "steps must be within -64..64 frames");
}

void parse_localizer_section(const YAML::Node& node, const std::string& where,
                             LocalizerConfig& config) {
  yaml::check_keys(node, where, kLocalizerKeys);
  SearchConfig& s = config.search;
  s.non_match_cost = get<float>(node, "non_match_cost", where, "a number");
  {
    const YAML::Node list = yaml::require(node, "speeds", where);
    if (!list.IsSequence() || list.size() == 0)
      throw make_error(where + ".speeds", "expected a list of speeds such as [1/2, 1, 2]");
    s.speeds.clear();
    for (const auto& item : list) {
      if (!item.IsScalar())
        throw make_error(where + ".speeds", "expected a list of speeds such as [1/2, 1, 2]");
      try {
        s.speeds.push_back(parse_speed(item.as<std::string>()));
      } catch (const Error& e) {
        throw make_error(where + ".speeds", e.what());
      }
    }
  }
  s.speed_change_cost = get<float>(node, "speed_change_cost", where, "a number");
  s.speed_entry_cost = get<float>(node, "speed_entry_cost", where, "a number");
  s.step_min = get<int>(node, "step_min", where, "a whole number");
  s.step_max = get<int>(node, "step_max", where, "a whole number");
  s.transition_penalty = get<float>(node, "transition_penalty", where, "a number");
  s.sigma = get<float>(node, "sigma", where, "a number (0 = estimate)");
  try {
    s.normalisation =
        parse_cost_normalisation(get<std::string>(node, "normalisation", where, "a name"));
  } catch (const Error& e) {
    throw make_error(where + ".normalisation", e.what());
  }
  s.normalisation_window = get<int>(node, "normalisation_window", where, "a whole number");
  s.contrast_floor = get<float>(node, "contrast_floor", where, "a number");
  s.contrast_leave_one_out = get<bool>(node, "contrast_leave_one_out", where, "true or false");
  s.standout_entry = get<bool>(node, "standout_entry", where, "true or false");
  s.background_frames = get<std::size_t>(node, "background_frames", where, "a whole number");
  s.distinct_radius = get<int>(node, "distinct_radius", where, "a whole number");
  s.margin_window = get<int>(node, "margin_window", where, "a whole number");
  s.off_map_margin = get<float>(node, "off_map_margin", where, "a number");
  s.confidence_center = get<float>(node, "confidence_center", where, "a number");
  s.confidence_slope = get<float>(node, "confidence_slope", where, "a number");
  s.decay = get<float>(node, "decay", where, "a number");
  s.expansion_rate = get<float>(node, "expansion_rate", where, "a number");
  s.max_nodes = get<std::size_t>(node, "max_nodes", where, "a whole number");
  s.hypothesis_radius = get<int>(node, "hypothesis_radius", where, "a whole number");
  s.switch_cost = get<float>(node, "switch_cost", where, "a number");
  s.lost_window = get<int>(node, "lost_window", where, "a whole number");
  s.lost_fraction = get<float>(node, "lost_fraction", where, "a number");
  s.relocalization_candidates =
      get<std::size_t>(node, "relocalization_candidates", where, "a whole number");
  s.relocalization_cost = get<float>(node, "relocalization_cost", where, "a number");
  s.relocalization_interval =
      get<std::size_t>(node, "relocalization_interval", where, "a whole number");
  s.relocalization_trace =
      get<std::size_t>(node, "relocalization_trace", where, "a whole number");
  s.relocalization_confidence = get<float>(node, "relocalization_confidence", where, "a number");
  s.max_lag = get<std::size_t>(node, "max_lag", where, "a whole number");
  try {
    config.float_metric =
        parse_float_metric(get<std::string>(node, "float_metric", where, "a name"));
  } catch (const Error& e) {
    throw make_error(where + ".float_metric", e.what());
  }
  config.candidate_index = get<std::string>(node, "candidate_index", where, "a name");
  check_localizer_config(config, where);
}

LocalizerConfig load_localizer_config(const std::string& path) {
  return localizer_config_from_root(load_yaml_file(path, "config file"), path);
}

LocalizerConfig localizer_config_from_root(const YAML::Node& root, const std::string& path) {
  if (!root.IsMap()) throw make_error(path, "expected a mapping at the top level");
  for (const auto& kv : root) {
    // A section name that is a list or mapping is no name (found by fuzzing).
    if (!kv.first.IsScalar()) throw make_error(path, "a section name must be a plain name");
    const std::string key = kv.first.as<std::string>();
    if (key != "descriptor" && key != "localizer" && key != "map")
      throw make_error(path, "unknown section '" + key + "' (known: descriptor, localizer, map)");
  }
  LocalizerConfig config;
  config.descriptor = descriptor_config_from_root(root, path);
  if (!root["localizer"]) throw make_error(path, "missing section 'localizer'");
  parse_localizer_section(root["localizer"], path + ": localizer", config);
  return config;
}

}  // namespace seqloc
