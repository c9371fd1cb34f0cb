#include "mapping/link.hpp"

#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"
#include "hashing/candidate_index.hpp"
#include "io/error.hpp"

namespace seqloc {

std::vector<Correspondence> link_by_appearance(
    const Map& map, const LocalizerConfig& config, LinkReport* report,
    const std::function<void(std::size_t, std::size_t)>& progress) {
  if (map.sequence_count() < 2) throw Error("linking needs a map of at least two sequences");
  LinkReport rep;
  std::vector<Correspondence> out;
  const std::size_t n = map.sequence_count();
  const std::size_t pairs = n * (n - 1) / 2;
  for (std::uint32_t a = 0; a < n; ++a) {
    for (std::uint32_t b = a + 1; b < n; ++b) {
      const DescriptorMatrix& ref = map.sequence(a).descriptors();
      const DescriptorMatrix& query = map.sequence(b).descriptors();
      if (ref.empty() || query.empty()) continue;
      DescriptorCosts costs({&ref}, config.float_metric);
      PlainLayout layout({static_cast<std::uint32_t>(ref.rows())});
      LazySearch search(layout, config.search);
      const auto index = make_candidate_index(config.candidate_index, config.float_metric);
      index->add_sequence(ref);
      for (std::size_t q = 0; q < query.rows(); ++q) {
        costs.set_query(query, q);
        std::vector<FrameRef> cands;
        if (search.needs_candidates())
          for (const Candidate& c :
               index->search(query, q, config.search.relocalization_candidates))
            cands.push_back(c.frame);
        search.step(costs, cands);
      }
      // The final path, not the online answers: later frames revise earlier ones.
      for (const PathEntry& e : search.finish()) {
        if (!e.real) continue;
        out.push_back(
            {FrameRef{a, e.match.frame}, FrameRef{b, static_cast<std::uint32_t>(e.query)}});
        ++rep.matched;
      }
      rep.queries += query.rows();
      ++rep.pairs_of_sequences;
      if (progress) progress(rep.pairs_of_sequences, pairs);
    }
  }
  if (report) *report = rep;
  return out;
}

}  // namespace seqloc
