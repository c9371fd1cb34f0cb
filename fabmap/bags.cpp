#include "fabmap/bags.hpp"

#include <algorithm>

#include "io/error.hpp"

namespace seqloc::fabmap {

WordCounts count_words(const std::vector<std::uint32_t>& words) {
  std::vector<std::uint32_t> w = words;
  std::sort(w.begin(), w.end());
  WordCounts out;
  for (std::uint32_t x : w) {
    if (!out.empty() && out.back().first == x)
      ++out.back().second;
    else
      out.emplace_back(x, 1u);
  }
  return out;
}

Bag bag_of(const WordCounts& counts, std::uint32_t min_count) {
  if (min_count < 1) throw make_error("bag of words", "min_count must be at least 1");
  Bag bag;
  for (const auto& [word, n] : counts)
    if (n >= min_count) bag.push_back(word);
  return bag;
}

WordCounts sum_counts(const std::vector<WordCounts>& frames, std::size_t first, std::size_t n) {
  WordCounts out;
  const std::size_t end = std::min(frames.size(), first + n);
  for (std::size_t f = first; f < end; ++f) {
    WordCounts merged;
    merged.reserve(out.size() + frames[f].size());
    std::size_t i = 0, j = 0;
    const WordCounts& b = frames[f];
    while (i < out.size() || j < b.size()) {
      if (j == b.size() || (i < out.size() && out[i].first < b[j].first))
        merged.push_back(out[i++]);
      else if (i == out.size() || b[j].first < out[i].first)
        merged.push_back(b[j++]);
      else
        merged.emplace_back(out[i].first, out[i].second + b[j].second), ++i, ++j;
    }
    out = std::move(merged);
  }
  return out;
}

std::vector<Bag> group_bags(const std::vector<WordCounts>& frames, const Grouping& grouping) {
  if (grouping.size < 1) throw make_error("grouping.size", "must be at least 1");
  std::vector<Bag> bags;
  const std::size_t groups = grouping.groups(frames.size());
  bags.reserve(groups);
  for (std::size_t g = 0; g < groups; ++g)
    bags.push_back(
        bag_of(sum_counts(frames, g * grouping.size, grouping.size), grouping.min_count));
  return bags;
}

double mean_density(const std::vector<Bag>& bags, std::size_t vocabulary) {
  if (bags.empty() || vocabulary == 0) return 0.0;
  double total = 0;
  for (const Bag& b : bags) total += static_cast<double>(b.size());
  return total / static_cast<double>(bags.size()) / static_cast<double>(vocabulary);
}

}  // namespace seqloc::fabmap
