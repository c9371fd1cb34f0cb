#pragma once
// Correspondences from appearance, for drives without positions: each reference sequence
// is localized against each other one with the graph search (the later sequence as the
// query stream, the earlier one as the map), and every real node of the final path becomes
// a correspondence M(j, t).
#include <functional>
#include <vector>

#include "engine/localizer_config.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct LinkReport {
  std::size_t pairs_of_sequences = 0;
  std::size_t queries = 0;
  std::size_t matched = 0;  // real final-path nodes = correspondences found
};

// Progress: (pairs done, pairs in all).
std::vector<Correspondence> link_by_appearance(
    const Map& map, const LocalizerConfig& config, LinkReport* report = nullptr,
    const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace seqloc
