#include "maps/map_config.hpp"

#include <cmath>

#include "features/descriptor_config.hpp"
#include "io/error.hpp"

namespace seqloc {

MapConfig parse_map_config(const YAML::Node& node, const std::string& where) {
  if (!node.IsMap()) throw make_error(where, "expected a mapping of keys");
  for (const auto& kv : node) {
    // A key that is a list or a mapping ('? [a]: 1'): an error naming it, not yaml-cpp's
    // conversion exception (found by the config fuzzer).
    if (!kv.first.IsScalar()) throw make_error(where, "a key must be a plain name");
    const std::string key = kv.first.as<std::string>();
    if (key != "correspondence_radius_m")
      throw make_error(where, "unknown key '" + key + "' (known keys: correspondence_radius_m)");
  }
  if (!node["correspondence_radius_m"])
    throw make_error(where, "missing key 'correspondence_radius_m'");
  MapConfig c;
  const std::string w = where + ".correspondence_radius_m";
  try {
    if (!node["correspondence_radius_m"].IsScalar())
      throw YAML::Exception(YAML::Mark::null_mark(), "");
    c.correspondence_radius_m = node["correspondence_radius_m"].as<double>();
  } catch (const YAML::Exception&) {
    throw make_error(w, "expected a number of metres");
  }
  if (!(c.correspondence_radius_m > 0) || !std::isfinite(c.correspondence_radius_m))
    throw make_error(w, "must be a positive number of metres");
  return c;
}

MapConfig load_map_config(const std::string& path) {
  return map_config_from_root(load_yaml_file(path, "config file"), path);
}

MapConfig map_config_from_root(const YAML::Node& root, const std::string& path) {
  if (!root.IsMap()) throw make_error(path, "expected a mapping at the top level");
  if (!root["map"]) throw make_error(path, "missing section 'map'");
  return parse_map_config(root["map"], path + ": map");
}

}  // namespace seqloc
