#pragma once
// Strict reading of YAML fields, shared by every config and manifest reader: an unknown key,
// a missing key or a value of the wrong type is an error naming where it is and what was
// expected; nothing falls back to a silent default.
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "io/error.hpp"

namespace seqloc::yaml {

// Every key of `node` must be one of `known` (listed in the message, in the given order).
inline void check_keys(const YAML::Node& node, const std::string& where,
                       const std::vector<std::string>& known) {
  if (!node.IsMap()) throw make_error(where, "expected a mapping of keys");
  for (const auto& kv : node) {
    // A key that is itself a list or mapping ("? a: b") is no name (found by fuzzing).
    if (!kv.first.IsScalar())
      throw make_error(where, "line " + std::to_string(kv.first.Mark().line + 1) +
                                  ": a key must be a plain name");
    const std::string key = kv.first.as<std::string>();
    bool ok = false;
    for (const auto& k : known) ok = ok || key == k;
    if (!ok) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw make_error(where, "unknown key '" + key + "' (known keys: " + list + ")");
    }
  }
}

inline YAML::Node require(const YAML::Node& node, const std::string& key,
                          const std::string& where) {
  if (!node.IsMap()) throw make_error(where, "expected a mapping of keys");
  const YAML::Node v = node[key];
  if (!v) throw make_error(where, "missing key '" + key + "'");
  return v;
}

// A scalar of type T; `expected` says what it should have been ("a whole number").
template <typename T>
T scalar(const YAML::Node& node, const std::string& key, const std::string& where,
         const char* expected) {
  const YAML::Node v = require(node, key, where);
  try {
    if (!v.IsScalar()) throw YAML::Exception(YAML::Mark::null_mark(), "not a scalar");
    return v.as<T>();
  } catch (const YAML::Exception&) {
    throw make_error(where + "." + key, std::string("expected ") + expected);
  }
}

}  // namespace seqloc::yaml
