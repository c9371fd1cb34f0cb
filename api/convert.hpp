#pragma once
// The public Config (include/seqloc/config.hpp) to and from the engine's LocalizerConfig.
// Private to api/: the engine's types stay out of the installed headers.
#include "engine/localizer_config.hpp"
#include "maps/map_config.hpp"
#include "seqloc/config.hpp"

namespace seqloc::api {

// Checked as a YAML config is (the same functions and messages); `where` names the config
// in messages ("config" for one made in code, the file for a loaded one).
LocalizerConfig to_engine(const Config& config, const std::string& where = "config");
Config from_engine(const LocalizerConfig& config, const MapConfig& map);

}  // namespace seqloc::api
