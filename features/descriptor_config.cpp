#include "features/descriptor_config.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/file_input.hpp"
#include "io/npy.hpp"
#include "io/yaml_fields.hpp"

namespace fs = std::filesystem;

namespace seqloc {

using yaml::check_keys;
using yaml::require;
using yaml::scalar;

void check_descriptor_method(const std::string& method, const std::string& where) {
  if (method != "ldb" && method != "thumbnail")
    throw make_error(where + ".method",
                     "unknown method '" + method + "' (expected ldb or thumbnail)");
}

void check_descriptor_group(int group, const std::string& where) {
  if (group < 1) throw make_error(where + ".group", "must be at least 1");
  if (group > 10000) throw make_error(where + ".group", "must be at most 10000");
}

void check_thumbnail_params(const ThumbnailParams& t, const std::string& where) {
  if (t.width < 1 || t.height < 1 || t.patch < 1)
    throw make_error(where, "width, height and patch must be at least 1");
  // A thumbnail is a few hundred pixels (SeqSLAM: 64x32); the bound keeps a typo from
  // allocating gigabytes per image.
  if (t.width > 4096 || t.height > 4096 || t.patch > 4096)
    throw make_error(where, "width, height and patch must be at most 4096");
}

DescriptorConfig parse_descriptor_config(const YAML::Node& node, const std::string& where,
                                         const std::string& base_dir) {
  check_keys(node, where, {"method", "channels", "ldb_bits", "group", "thumbnail"});
  DescriptorConfig c;
  c.method = scalar<std::string>(node, "method", where, "ldb or thumbnail");
  check_descriptor_method(c.method, where);
  const YAML::Node channels = require(node, "channels", where);
  if (!channels.IsSequence() || channels.size() == 0)
    throw make_error(where + ".channels", "expected a non-empty list, e.g. [grey, ii:0.48]");
  c.channels.clear();
  for (const auto& ch : channels) {
    try {
      c.channels.push_back(parse_channel(ch.as<std::string>()));
    } catch (const Error& e) {
      throw make_error(where + ".channels", e.what());
    } catch (const YAML::Exception&) {
      throw make_error(where + ".channels", "expected channel names");
    }
  }
  c.group = scalar<int>(node, "group", where, "a whole number >= 1");
  check_descriptor_group(c.group, where);
  if (c.method == "ldb") {
    const std::string bits =
        scalar<std::string>(node, "ldb_bits", where, "even256, full, or a selection file");
    if (bits == "even256") {
      c.ldb_selection = default_ldb_selection();
    } else if (bits == "full") {
      c.ldb_selection = full_ldb_selection();
    } else {
      fs::path p(bits);
      if (p.is_relative() && !base_dir.empty()) p = fs::path(base_dir) / p;
      try {
        c.ldb_selection = read_ldb_selection(p.string());
      } catch (const Error& e) {
        throw make_error(where + ".ldb_bits", e.what());
      }
    }
  } else if (node["ldb_bits"]) {
    throw make_error(where + ".ldb_bits", "only meaningful with method ldb");
  }
  if (c.method == "thumbnail") {
    const YAML::Node t = require(node, "thumbnail", where);
    const std::string tw = where + ".thumbnail";
    check_keys(t, tw, {"width", "height", "patch", "unit_norm"});
    c.thumbnail.width = scalar<int>(t, "width", tw, "a whole number");
    c.thumbnail.height = scalar<int>(t, "height", tw, "a whole number");
    c.thumbnail.patch = scalar<int>(t, "patch", tw, "a whole number");
    c.thumbnail.unit_norm = scalar<bool>(t, "unit_norm", tw, "true or false");
    check_thumbnail_params(c.thumbnail, tw);
  } else if (node["thumbnail"]) {
    throw make_error(where + ".thumbnail", "only meaningful with method thumbnail");
  }
  return c;
}

void check_unique_keys(const YAML::Node& node, const std::string& where) {
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
      if (kv.first.IsScalar() && !seen.insert(key).second) {
        const auto mark = kv.first.Mark();
        throw make_error(where, "line " + std::to_string(mark.line + 1) + ": key '" + key +
                                    "' appears twice (only one can count)");
      }
      check_unique_keys(kv.second, where);
    }
  } else if (node.IsSequence()) {
    for (const auto& v : node) check_unique_keys(v, where);
  }
}

YAML::Node load_yaml_file(const std::string& path, const std::string& what) {
  const std::string text = [&] {
    try {
      return read_regular_file(path, what, std::size_t{16} << 20);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + " (cannot open " + what + ")");
    }
  }();
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw make_error(path, std::string("not valid YAML: ") + e.what());
  }
  check_unique_keys(root, path);
  return root;
}

DescriptorConfig load_descriptor_config(const std::string& path) {
  return descriptor_config_from_root(load_yaml_file(path, "config file"), path);
}

DescriptorConfig descriptor_config_from_root(const YAML::Node& root, const std::string& path) {
  if (!root.IsMap()) throw make_error(path, "expected a mapping at the top level");
  if (!root["descriptor"]) throw make_error(path, "missing section 'descriptor'");
  return parse_descriptor_config(root["descriptor"], path + ": descriptor",
                                 fs::path(path).parent_path().string());
}

LdbSelection read_ldb_selection(const std::string& path) {
  return ldb_selection_from_root(load_yaml_file(path, "LDB selection file"), path);
}

LdbSelection ldb_selection_from_root(const YAML::Node& root, const std::string& path) {
  check_keys(root, path, {"name", "bits"});
  const std::string name = scalar<std::string>(root, "name", path, "a name");
  const YAML::Node bits = require(root, "bits", path);
  if (!bits.IsSequence()) throw make_error(path + ": bits", "expected a list of bit indices");
  std::vector<std::uint16_t> idx;
  for (std::size_t k = 0; k < bits.size(); ++k) {
    int v = -1;
    try {
      v = bits[k].as<int>();
    } catch (const YAML::Exception&) {
      throw make_error(path + ": bits", "entry " + std::to_string(k) + " is not a whole number");
    }
    if (v < 0 || v >= static_cast<int>(kLdbFullBits))
      throw make_error(path + ": bits", "entry " + std::to_string(k) + " (" + std::to_string(v) +
                                            ") is out of range 0..1385");
    idx.push_back(static_cast<std::uint16_t>(v));
  }
  return make_ldb_selection(name, std::move(idx), path);
}

void write_ldb_selection(const std::string& path, const LdbSelection& selection) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "name" << YAML::Value << selection.name;
  out << YAML::Key << "bits" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (auto b : selection.bits) out << static_cast<int>(b);
  out << YAML::EndSeq << YAML::EndMap;
  write_file_atomically(path, std::string(out.c_str()) + "\n");
}

}  // namespace seqloc
