#pragma once
// The `descriptor:` section of a seqloc YAML config, and LDB selection files.
// Every key is documented in configs/default.yaml. Unknown keys are an error, and so
// is a missing key: a config says what it means, it never falls back silently.
#include <string>

#include <yaml-cpp/yaml.h>

#include "features/describer.hpp"

namespace seqloc {

// `node` is the descriptor section; `where` names it in messages ("cfg.yaml: descriptor").
// `base_dir` resolves a relative ldb_bits file path.
DescriptorConfig parse_descriptor_config(const YAML::Node& node, const std::string& where,
                                         const std::string& base_dir);

// The checks of the section's values, shared with configs made in code (seqloc/config.hpp):
// `where` names the section ("cfg.yaml: descriptor"; thumbnail: "...: descriptor.thumbnail").
void check_descriptor_method(const std::string& method, const std::string& where);
void check_descriptor_group(int group, const std::string& where);
void check_thumbnail_params(const ThumbnailParams& thumbnail, const std::string& where);

// Reads the `descriptor` section of a config file (other top-level sections belong to
// other modules and are not read here).
DescriptorConfig load_descriptor_config(const std::string& path);
// The same from the file's parsed root (load_yaml_file): `path` names it in messages and
// resolves a relative ldb_bits file. The load_* functions of every section are
// load_yaml_file + *_from_root, so one parse can feed every section reader.
DescriptorConfig descriptor_config_from_root(const YAML::Node& root, const std::string& path);

// Selection file: YAML with `name` and `bits` (a list of indices into the full string).
LdbSelection read_ldb_selection(const std::string& path);
LdbSelection ldb_selection_from_root(const YAML::Node& root, const std::string& path);
// Written atomically (temporary file, then rename).
void write_ldb_selection(const std::string& path, const LdbSelection& selection);

// A YAML file's root; throws seqloc::Error naming the file when it cannot be opened or
// is not valid YAML. `what` says what the file is ("config file", "LDB selection file").
YAML::Node load_yaml_file(const std::string& path, const std::string& what);
// Throws "<where>: line N: key 'K' appears twice" for a mapping anywhere in `node` with a
// repeated key (yaml-cpp keeps both and a lookup sees only the first).
void check_unique_keys(const YAML::Node& node, const std::string& where);

}  // namespace seqloc
