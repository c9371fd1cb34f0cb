#include "hashing/index_spec.hpp"

#include <cctype>

#include "io/error.hpp"

namespace seqloc {

namespace {
Error spec_error(const std::string& text, const std::string& what) {
  return Error("candidate index '" + text + "': " + what);
}
}  // namespace

IndexSpec parse_index_spec(const std::string& text) {
  IndexSpec s;
  s.text = text;
  const auto colon = text.find(':');
  s.name = text.substr(0, colon);
  if (s.name.empty()) throw spec_error(text, "no index name before the parameters");
  if (colon == std::string::npos) return s;
  const std::string rest = text.substr(colon + 1);
  if (rest.empty()) throw spec_error(text, "':' but no parameters after it");
  std::size_t at = 0;
  while (at <= rest.size()) {
    const auto comma = std::min(rest.find(',', at), rest.size());
    const std::string item = rest.substr(at, comma - at);
    const auto eq = item.find('=');
    if (item.empty()) throw spec_error(text, "an empty parameter (two commas, or one at the end)");
    if (eq == std::string::npos || eq == 0)
      throw spec_error(text, "parameter '" + item + "' is not of the form key=value");
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    if (value.empty()) throw spec_error(text, "parameter '" + key + "' has no value");
    if (!s.raw.emplace(key, value).second)
      throw spec_error(text, "parameter '" + key + "' given twice");
    if (value.size() <= 18 && value.find_first_not_of("0123456789") == std::string::npos)
      s.params.emplace(key, std::stoull(value));
    at = comma + 1;
  }
  return s;
}

std::uint64_t IndexSpec::get(const std::string& key, std::uint64_t fallback, std::uint64_t lo,
                             std::uint64_t hi) const {
  const auto it = params.find(key);
  if (it == params.end()) {
    const auto r = raw.find(key);
    if (r != raw.end())
      throw spec_error(text, "parameter '" + key + "' must be a whole number, got '" + r->second +
                                 "'");
    return fallback;
  }
  if (it->second < lo || it->second > hi)
    throw spec_error(text, "parameter '" + key + "' must be in [" + std::to_string(lo) + ", " +
                               std::to_string(hi) + "], got " + std::to_string(it->second));
  return it->second;
}

std::string IndexSpec::text_of(const std::string& key, const std::string& fallback) const {
  const auto it = raw.find(key);
  return it == raw.end() ? fallback : it->second;
}

void IndexSpec::allow_only(const std::vector<std::string>& known) const {
  for (const auto& [key, value] : raw) {
    bool ok = false;
    for (const auto& k : known) ok = ok || k == key;
    if (ok) continue;
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    throw spec_error(text, "unknown parameter '" + key + "' (" + name + " takes " +
                               (list.empty() ? "none" : list) + ")");
  }
}

}  // namespace seqloc
