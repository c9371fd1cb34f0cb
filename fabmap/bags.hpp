#pragma once
// Bags of words: per image the count of each word (sparse, ascending word), and the binary
// bag FAB-MAP works on (the words present, ascending). Paper 002's grouping: the counts of
// n consecutive frames summed, a word present only when seen at least t times, so grouped
// bags keep the sparsity the Chow-Liu tree was trained on.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace seqloc::fabmap {

using WordCounts = std::vector<std::pair<std::uint32_t, std::uint32_t>>;  // (word, count)
using Bag = std::vector<std::uint32_t>;                                   // present words

// Counts of a list of words (any order, repeats allowed).
WordCounts count_words(const std::vector<std::uint32_t>& words);
// The words seen at least `min_count` times (min_count >= 1).
Bag bag_of(const WordCounts& counts, std::uint32_t min_count = 1);
// Sum of the counts of frames [first, first + n) (clipped to the end).
WordCounts sum_counts(const std::vector<WordCounts>& frames, std::size_t first, std::size_t n);

// Groups of `size` consecutive frames: group g = frames [g * size, min((g + 1) * size, count)).
struct Grouping {
  std::size_t size = 1;
  std::uint32_t min_count = 1;
  std::size_t groups(std::size_t frames) const { return (frames + size - 1) / size; }
};
// One bag per group (size 1 and min_count 1: one bag per frame, every word seen).
std::vector<Bag> group_bags(const std::vector<WordCounts>& frames, const Grouping& grouping);

// Mean number of words per bag over the vocabulary size (the density paper 002 reports).
double mean_density(const std::vector<Bag>& bags, std::size_t vocabulary);

}  // namespace seqloc::fabmap
