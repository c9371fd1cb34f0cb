#pragma once
// The candidate-index factory string, FAISS style: a name and optional parameters,
// "name" or "name:key=value,key=value". Values are whole numbers, except the few that an
// index reads as text (text_of(): e.g. redis's nodes=HOST:PORT+HOST:PORT). Errors name the
// whole string and what is wrong with it.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace seqloc {

struct IndexSpec {
  std::string text;  // the string as given, for messages
  std::string name;
  std::map<std::string, std::uint64_t> params;  // the values that are whole numbers
  std::map<std::string, std::string> raw;        // every value as written

  // The value of `key`, or `fallback` when absent; throws when it is outside [lo, hi].
  std::uint64_t get(const std::string& key, std::uint64_t fallback, std::uint64_t lo,
                    std::uint64_t hi) const;
  // The value of `key` as text, or `fallback` when absent.
  std::string text_of(const std::string& key, const std::string& fallback) const;
  // Throws when a parameter is not one of `known`.
  void allow_only(const std::vector<std::string>& known) const;
};

// Throws seqloc::Error on a malformed string.
IndexSpec parse_index_spec(const std::string& text);

}  // namespace seqloc
