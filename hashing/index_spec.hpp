#pragma once
// The candidate-index factory string, FAISS style: a name and optional parameters,
// "name" or "name:key=value,key=value". Every value is a whole number. Errors name the
// whole string and what is wrong with it.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace seqloc {

struct IndexSpec {
  std::string text;  // the string as given, for messages
  std::string name;
  std::map<std::string, std::uint64_t> params;

  // The value of `key`, or `fallback` when absent; throws when it is outside [lo, hi].
  std::uint64_t get(const std::string& key, std::uint64_t fallback, std::uint64_t lo,
                    std::uint64_t hi) const;
  // Throws when a parameter is not one of `known`.
  void allow_only(const std::vector<std::string>& known) const;
};

// Throws seqloc::Error on a malformed string.
IndexSpec parse_index_spec(const std::string& text);

}  // namespace seqloc
