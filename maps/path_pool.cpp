#include "maps/path_pool.hpp"

#include <algorithm>
#include <limits>

#include "io/error.hpp"

namespace seqloc {

PathPool PathPool::build(const std::vector<std::string_view>& paths) {
  PathPool pool;
  if (paths.empty()) return pool;
  // Longest common prefix, then the longest common suffix of what is left, so the two
  // never overlap ("a1.png" and "a11.png" keep "a1" + "" / "1" + ".png").
  std::size_t pre = paths[0].size();
  for (const auto& p : paths) {
    std::size_t k = 0;
    const std::size_t lim = std::min(pre, p.size());
    while (k < lim && p[k] == paths[0][k]) ++k;
    pre = k;
  }
  std::size_t suf = std::numeric_limits<std::size_t>::max();
  for (const auto& p : paths) suf = std::min(suf, p.size() - pre);
  for (const auto& p : paths) {
    std::size_t k = 0;
    while (k < suf && p[p.size() - 1 - k] == paths[0][paths[0].size() - 1 - k]) ++k;
    suf = k;
  }
  pool.prefix_ = std::string(paths[0].substr(0, pre));
  pool.suffix_ = std::string(paths[0].substr(paths[0].size() - suf));
  std::size_t total = 0;
  for (const auto& p : paths) total += p.size() - pre - suf;
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw Error("source paths: more than 4 GiB of distinct path text in one sequence");
  pool.chars_.reserve(total);
  pool.offsets_.reserve(paths.size() + 1);
  pool.offsets_.push_back(0);
  for (const auto& p : paths) {
    pool.chars_.append(p.substr(pre, p.size() - pre - suf));
    pool.offsets_.push_back(static_cast<std::uint32_t>(pool.chars_.size()));
  }
  return pool;
}

PathPool PathPool::build(const std::vector<std::string>& paths) {
  std::vector<std::string_view> views(paths.begin(), paths.end());
  return build(views);
}

std::string PathPool::at(std::size_t i) const {
  if (i >= size()) throw Error("source path " + std::to_string(i) + " out of range");
  std::string s;
  const std::string_view mid = middle(i);
  s.reserve(prefix_.size() + mid.size() + suffix_.size());
  s.append(prefix_).append(mid).append(suffix_);
  return s;
}

std::size_t PathPool::memory_bytes() const {
  return chars_.capacity() + offsets_.capacity() * sizeof(std::uint32_t) + prefix_.capacity() +
         suffix_.capacity();
}

}  // namespace seqloc
