#pragma once
// The map's topology: a Boost.Graph graph whose vertices are the map's frames (vertex =
// FrameId) with two kinds of edges - consecutive frames of one sequence, and
// correspondences between sequences - and the "places" it defines: the connected
// components of the correspondence edges alone. A frame that corresponds to nothing is a
// place of its own. Evaluation asks "which place is (t, j) in" and "all (t', j') of that
// place"; the search follows both kinds of edges.
//
// The graph is boost::compressed_sparse_row_graph with 32-bit vertex and edge indices:
// 4 bytes per vertex + 5 per directed edge (every edge is stored in both directions, so
// the directed CSR graph behaves as an undirected one). It is derived data, built on
// demand from a Map (tens of milliseconds per million frames, see bench map), so the map
// itself stays small; a MapTopology does not refer back to its Map.
#include <cstdint>

#include <boost/graph/compressed_sparse_row_graph.hpp>

#include "maps/map.hpp"

namespace seqloc {

enum class TopologyEdgeKind : std::uint8_t { Consecutive, Correspondence };

struct TopologyEdge {
  TopologyEdgeKind kind = TopologyEdgeKind::Consecutive;
};

using TopologyGraph =
    boost::compressed_sparse_row_graph<boost::directedS, boost::no_property, TopologyEdge,
                                       boost::no_property, std::uint32_t, std::uint32_t>;

class MapTopology {
 public:
  explicit MapTopology(const Map& map);

  const TopologyGraph& graph() const { return graph_; }

  std::size_t place_count() const { return place_offsets_.size() - 1; }
  // The place of a frame (O(1)).
  std::uint32_t place_of(FrameId id) const { return place_of_[id]; }
  // Every frame of a place, ascending by FrameId (O(1) to get, O(size) to read).
  Span<FrameId> place(std::uint32_t p) const {
    return {place_members_.data() + place_offsets_[p], place_offsets_[p + 1] - place_offsets_[p]};
  }
  // Places with frames of at least two sequences.
  std::size_t shared_place_count() const { return shared_places_; }

  std::size_t memory_bytes() const;

 private:
  TopologyGraph graph_;
  std::vector<std::uint32_t> place_of_;
  std::vector<std::uint32_t> place_offsets_;
  std::vector<FrameId> place_members_;
  std::size_t shared_places_ = 0;
};

}  // namespace seqloc
