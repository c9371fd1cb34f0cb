#pragma once
// The Chow-Liu tree of FAB-MAP: the tree-shaped distribution over word occurrences closest
// (in KL divergence) to the training bags, i.e. the maximum spanning tree of the complete
// graph weighted by the mutual information of every pair of words (Chow and Liu 1968;
// Cummins and Newman 2008). The spanning tree is Boost.Graph's Kruskal (on -MI).
//
// Candidate edges: each word's `candidates` strongest partners enter the spanning tree, so
// memory stays O(V * candidates) for vocabularies of 100k words. They are found from the
// words that co-occur with it and the most frequent words that do not (without
// co-occurrence the mutual information depends on the other word's count alone and grows
// with it), so time is O(co-occurrences + V * candidates), not O(V^2). With candidates >= V - 1 the tree is the exact maximum
// spanning tree. A word left in another component (possible only with few candidates) has
// its component hung under the root, so the result is always one tree.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "fabmap/bags.hpp"

namespace seqloc::fabmap {

struct ChowLiuOptions {
  std::size_t candidates = 64;  // strongest partners per word offered to the spanning tree
  double smoothing = 1.0;       // Laplace pseudo-count of the marginals and conditionals
  // Cost every pair (O(V^2)): the plain version the sparse candidate search is tested
  // against; not a config key.
  bool exhaustive_pairs = false;
};

struct ChowLiuTree {
  std::size_t words() const { return parent.size(); }
  // parent[q] = the parent word of q, -1 for the root (word 0).
  std::vector<std::int32_t> parent;
  std::vector<double> p_z;           // p(z_q = 1)
  std::vector<double> p_z_given_p;   // p(z_q = 1 | z_parent = 1); the root: p(z_q = 1)
  std::vector<double> p_z_given_np;  // p(z_q = 1 | z_parent = 0); the root: p(z_q = 1)
  std::size_t training_bags = 0;
  // Throws seqloc::Error (naming `where`) unless it is one tree over its words with
  // probabilities in (0, 1).
  void validate(const std::string& where) const;
};

// Mutual information (nats) of two binary variables from counts over n samples: n_a and
// n_b samples with each, n_ab with both (0 log 0 = 0).
double mutual_information(std::size_t n, std::size_t n_a, std::size_t n_b, std::size_t n_ab);

ChowLiuTree train_chow_liu(const std::vector<Bag>& bags, std::size_t words,
                           const ChowLiuOptions& options = {});

// The undirected edges of the tree (smaller word first), sorted: for tests and reports.
std::vector<std::pair<std::uint32_t, std::uint32_t>> tree_edges(const ChowLiuTree& tree);

}  // namespace seqloc::fabmap
