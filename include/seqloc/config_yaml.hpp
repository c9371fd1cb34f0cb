#pragma once
// seqloc public API: a YAML config file into the plain Config struct (beside it, not
// inside it). The same reader as the command line's --config: unknown or missing keys,
// duplicate keys and out-of-range values are a seqloc::Error naming the file and key.
#include <string>

#include "seqloc/config.hpp"

namespace seqloc::api {

Config load_config(const std::string& path);

}  // namespace seqloc::api
