#include "maps/topology.hpp"

#include <boost/graph/connected_components.hpp>
#include <boost/graph/filtered_graph.hpp>
#include <boost/property_map/property_map.hpp>

#include "io/error.hpp"

namespace seqloc {

namespace {

struct IsCorrespondence {
  const TopologyGraph* g = nullptr;
  template <typename Edge>
  bool operator()(const Edge& e) const {
    return (*g)[e].kind == TopologyEdgeKind::Correspondence;
  }
};

}  // namespace

MapTopology::MapTopology(const Map& map) {
  const std::size_t n = map.frame_count();
  // Edges sorted by source, as the CSR constructor for sorted input wants: for each frame,
  // its predecessor, its successor, then its correspondences.
  std::size_t count = 2 * map.correspondence_count();
  for (const auto& s : map.sequences()) count += 2 * (s.size() - 1);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  std::vector<TopologyEdge> kinds;
  edges.reserve(count);
  kinds.reserve(count);
  for (std::size_t t = 0; t < map.sequence_count(); ++t) {
    const FrameId first = map.first_id(t), end = map.first_id(t + 1);
    for (FrameId v = first; v < end; ++v) {
      if (v > first) {
        edges.emplace_back(v, v - 1);
        kinds.push_back({TopologyEdgeKind::Consecutive});
      }
      if (v + 1 < end) {
        edges.emplace_back(v, v + 1);
        kinds.push_back({TopologyEdgeKind::Consecutive});
      }
      for (FrameId w : map.corresponding(v)) {
        edges.emplace_back(v, w);
        kinds.push_back({TopologyEdgeKind::Correspondence});
      }
    }
  }
  graph_ = TopologyGraph(boost::edges_are_sorted, edges.begin(), edges.end(), kinds.begin(),
                         static_cast<std::uint32_t>(n));
  edges = {};
  kinds = {};

  // Places: components of the correspondence edges only. The two-argument
  // connected_components runs one depth-first search; on this directed graph, which
  // holds every edge both ways, that finds exactly the undirected components.
  place_of_.assign(n, 0);
  std::size_t places = 0;
  if (n > 0) {
    boost::filtered_graph<TopologyGraph, IsCorrespondence> corr(graph_, IsCorrespondence{&graph_});
    places = boost::connected_components(
        corr, boost::make_iterator_property_map(place_of_.begin(),
                                                boost::get(boost::vertex_index, graph_)));
  }
  place_offsets_.assign(places + 1, 0);
  for (std::uint32_t p : place_of_) ++place_offsets_[p + 1];
  for (std::size_t p = 0; p < places; ++p) place_offsets_[p + 1] += place_offsets_[p];
  place_members_.resize(n);
  std::vector<std::uint32_t> fill(place_offsets_.begin(), place_offsets_.end() - 1);
  for (FrameId v = 0; v < n; ++v) place_members_[fill[place_of_[v]]++] = v;
  for (std::size_t p = 0; p < places; ++p) {
    const Span<FrameId> m = place(static_cast<std::uint32_t>(p));
    if (m.size() > 1 && map.ref(m[0]).sequence != map.ref(m[m.size() - 1]).sequence)
      ++shared_places_;
  }
}

std::size_t MapTopology::memory_bytes() const {
  const std::size_t v = boost::num_vertices(graph_), e = boost::num_edges(graph_);
  return (v + 1) * sizeof(std::uint32_t) + e * (sizeof(std::uint32_t) + sizeof(TopologyEdge)) +
         place_of_.capacity() * 4 + place_offsets_.capacity() * 4 + place_members_.capacity() * 4;
}

}  // namespace seqloc
