#include <cmath>

#include "api/convert.hpp"
#include "features/descriptor_config.hpp"
#include "io/error.hpp"
#include "seqloc/config_yaml.hpp"

namespace seqloc::api {

LocalizerConfig to_engine(const Config& c, const std::string& where) {
  LocalizerConfig e;
  const std::string dw = where + ": descriptor";
  const DescriptorSettings& d = c.descriptor;
  check_descriptor_method(d.method, dw);
  if (d.channels.empty())
    throw make_error(dw + ".channels", "expected a non-empty list, e.g. [grey, ii:0.48]");
  e.descriptor.method = d.method;
  e.descriptor.channels.clear();
  for (const std::string& ch : d.channels) {
    try {
      e.descriptor.channels.push_back(parse_channel(ch));
    } catch (const Error& err) {
      throw make_error(dw + ".channels", err.what());
    }
  }
  check_descriptor_group(d.group, dw);
  e.descriptor.group = d.group;
  if (d.method == "ldb") {
    if (!d.ldb_selection_bits.empty()) {
      e.descriptor.ldb_selection =
          make_ldb_selection(d.ldb_bits, d.ldb_selection_bits, dw + ".ldb_selection_bits");
    } else if (d.ldb_bits == "even256") {
      e.descriptor.ldb_selection = default_ldb_selection();
    } else if (d.ldb_bits == "full") {
      e.descriptor.ldb_selection = full_ldb_selection();
    } else {
      try {
        e.descriptor.ldb_selection = read_ldb_selection(d.ldb_bits);
      } catch (const Error& err) {
        throw make_error(dw + ".ldb_bits", err.what());
      }
    }
  }
  e.descriptor.thumbnail.width = d.thumbnail_width;
  e.descriptor.thumbnail.height = d.thumbnail_height;
  e.descriptor.thumbnail.patch = d.thumbnail_patch;
  e.descriptor.thumbnail.unit_norm = d.thumbnail_unit_norm;
  if (d.method == "thumbnail") check_thumbnail_params(e.descriptor.thumbnail, dw + ".thumbnail");

  const std::string lw = where + ": localizer";
  const SearchSettings& s = c.search;
  SearchConfig& o = e.search;
  o.non_match_cost = s.non_match_cost;
  if (s.speeds.empty())
    throw make_error(lw + ".speeds", "expected a list of speeds such as [1/2, 1, 2]");
  o.speeds.clear();
  for (const std::string& sp : s.speeds) {
    try {
      o.speeds.push_back(parse_speed(sp));
    } catch (const Error& err) {
      throw make_error(lw + ".speeds", err.what());
    }
  }
  o.speed_change_cost = s.speed_change_cost;
  o.speed_entry_cost = s.speed_entry_cost;
  o.step_min = s.step_min;
  o.step_max = s.step_max;
  o.transition_penalty = s.transition_penalty;
  o.sigma = s.sigma;
  try {
    o.normalisation = parse_cost_normalisation(s.normalisation);
  } catch (const Error& err) {
    throw make_error(lw + ".normalisation", err.what());
  }
  o.normalisation_window = s.normalisation_window;
  o.contrast_floor = s.contrast_floor;
  o.contrast_leave_one_out = s.contrast_leave_one_out;
  o.standout_entry = s.standout_entry;
  o.background_frames = s.background_frames;
  o.distinct_radius = s.distinct_radius;
  o.margin_window = s.margin_window;
  o.off_map_margin = s.off_map_margin;
  o.confidence_center = s.confidence_center;
  o.confidence_slope = s.confidence_slope;
  o.decay = s.decay;
  o.expansion_rate = s.expansion_rate;
  o.max_nodes = s.max_nodes;
  o.hypothesis_radius = s.hypothesis_radius;
  o.switch_cost = s.switch_cost;
  o.lost_window = s.lost_window;
  o.lost_fraction = s.lost_fraction;
  o.relocalization_candidates = s.relocalization_candidates;
  o.relocalization_cost = s.relocalization_cost;
  o.relocalization_interval = s.relocalization_interval;
  o.relocalization_confidence = s.relocalization_confidence;
  o.relocalization_trace = s.relocalization_trace;
  o.max_lag = s.max_lag;
  try {
    e.float_metric = parse_float_metric(c.float_metric);
  } catch (const Error& err) {
    throw make_error(lw + ".float_metric", err.what());
  }
  e.candidate_index = c.candidate_index;
  check_localizer_config(e, lw);
  if (!(c.correspondence_radius_m > 0) || !std::isfinite(c.correspondence_radius_m))
    throw make_error(where + ": map.correspondence_radius_m", "must be a positive number");
  return e;
}

Config from_engine(const LocalizerConfig& e, const MapConfig& map) {
  Config c;
  DescriptorSettings& d = c.descriptor;
  d.method = e.descriptor.method;
  d.channels.clear();
  for (const ChannelSpec& ch : e.descriptor.channels) d.channels.push_back(ch.name());
  const LdbSelection& sel = e.descriptor.ldb_selection;
  if (sel == default_ldb_selection()) {
    d.ldb_bits = "even256";
  } else if (sel == full_ldb_selection()) {
    d.ldb_bits = "full";
  } else {
    d.ldb_bits = sel.name;
    d.ldb_selection_bits = sel.bits;
  }
  d.thumbnail_width = e.descriptor.thumbnail.width;
  d.thumbnail_height = e.descriptor.thumbnail.height;
  d.thumbnail_patch = e.descriptor.thumbnail.patch;
  d.thumbnail_unit_norm = e.descriptor.thumbnail.unit_norm;
  d.group = e.descriptor.group;
  const SearchConfig& o = e.search;
  SearchSettings& s = c.search;
  s.non_match_cost = o.non_match_cost;
  s.speeds.clear();
  for (const Speed& sp : o.speeds) s.speeds.push_back(to_string(sp));
  s.speed_change_cost = o.speed_change_cost;
  s.speed_entry_cost = o.speed_entry_cost;
  s.step_min = o.step_min;
  s.step_max = o.step_max;
  s.transition_penalty = o.transition_penalty;
  s.sigma = o.sigma;
  s.normalisation = to_string(o.normalisation);
  s.normalisation_window = o.normalisation_window;
  s.contrast_floor = o.contrast_floor;
  s.contrast_leave_one_out = o.contrast_leave_one_out;
  s.standout_entry = o.standout_entry;
  s.background_frames = o.background_frames;
  s.distinct_radius = o.distinct_radius;
  s.margin_window = o.margin_window;
  s.off_map_margin = o.off_map_margin;
  s.confidence_center = o.confidence_center;
  s.confidence_slope = o.confidence_slope;
  s.decay = o.decay;
  s.expansion_rate = o.expansion_rate;
  s.max_nodes = o.max_nodes;
  s.hypothesis_radius = o.hypothesis_radius;
  s.switch_cost = o.switch_cost;
  s.lost_window = o.lost_window;
  s.lost_fraction = o.lost_fraction;
  s.relocalization_candidates = o.relocalization_candidates;
  s.relocalization_cost = o.relocalization_cost;
  s.relocalization_interval = o.relocalization_interval;
  s.relocalization_confidence = o.relocalization_confidence;
  s.relocalization_trace = o.relocalization_trace;
  s.max_lag = o.max_lag;
  c.float_metric = to_string(e.float_metric);
  c.candidate_index = e.candidate_index;
  c.correspondence_radius_m = map.correspondence_radius_m;
  return c;
}

void check_config(const Config& config) { to_engine(config); }

Config load_config(const std::string& path) {
  const LocalizerConfig e = load_localizer_config(path);
  // The map: section is optional in a Localizer's config (it is read by map builds).
  const YAML::Node root = load_yaml_file(path, "config file");
  MapConfig m;
  if (root["map"]) m = parse_map_config(root["map"], path + ": map");
  return from_engine(e, m);
}

}  // namespace seqloc::api
