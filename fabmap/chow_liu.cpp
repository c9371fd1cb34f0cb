#include "fabmap/chow_liu.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/kruskal_min_spanning_tree.hpp>

#include "io/error.hpp"

namespace seqloc::fabmap {

double mutual_information(std::size_t n, std::size_t n_a, std::size_t n_b, std::size_t n_ab) {
  if (n == 0) return 0.0;
  const double N = static_cast<double>(n);
  const double a = static_cast<double>(n_a), b = static_cast<double>(n_b);
  const double ab = static_cast<double>(n_ab);
  // Joint counts of (z_a, z_b) = (1,1), (1,0), (0,1), (0,0).
  const double joint[4] = {ab, a - ab, b - ab, N - a - b + ab};
  const double pa[4] = {a, a, N - a, N - a};
  const double pb[4] = {b, N - b, b, N - b};
  double mi = 0;
  for (int k = 0; k < 4; ++k)
    if (joint[k] > 0) mi += joint[k] / N * std::log(joint[k] * N / (pa[k] * pb[k]));
  return std::max(0.0, mi);
}

void ChowLiuTree::validate(const std::string& where) const {
  const std::size_t v = parent.size();
  if (v == 0) throw make_error(where, "Chow-Liu tree without words");
  if (p_z.size() != v || p_z_given_p.size() != v || p_z_given_np.size() != v)
    throw make_error(where, "Chow-Liu tree arrays of different lengths");
  std::size_t roots = 0;
  for (std::size_t q = 0; q < v; ++q) {
    if (parent[q] < 0)
      ++roots;
    else if (static_cast<std::size_t>(parent[q]) >= v || static_cast<std::size_t>(parent[q]) == q)
      throw make_error(where, "Chow-Liu tree: word " + std::to_string(q) + " has a bad parent");
    for (double p : {p_z[q], p_z_given_p[q], p_z_given_np[q]})
      if (!(p > 0 && p < 1)) throw make_error(where, "Chow-Liu tree: a probability outside (0, 1)");
  }
  if (roots != 1 || parent[0] != -1)
    throw make_error(where, "Chow-Liu tree: word 0 must be the one root");
  // Every word reaches the root without a cycle.
  std::vector<char> state(v, 0);  // 0 unknown, 1 on the current walk, 2 reaches the root
  state[0] = 2;
  std::vector<std::size_t> walk;
  for (std::size_t q = 0; q < v; ++q) {
    std::size_t x = q;
    walk.clear();
    while (state[x] == 0) {
      state[x] = 1;
      walk.push_back(x);
      x = static_cast<std::size_t>(parent[x]);
    }
    if (state[x] == 1) throw make_error(where, "Chow-Liu tree has a cycle");
    for (std::size_t w : walk) state[w] = 2;
  }
}

ChowLiuTree train_chow_liu(const std::vector<Bag>& bags, std::size_t words,
                           const ChowLiuOptions& options) {
  if (words < 1) throw make_error("chow-liu", "no words");
  if (bags.empty()) throw make_error("chow-liu", "no training bags");
  if (!(options.smoothing > 0)) throw make_error("chow-liu", "smoothing must be positive");
  const std::size_t n = bags.size();
  // Inverted lists: the bags containing each word.
  std::vector<std::vector<std::uint32_t>> has(words);
  for (std::size_t b = 0; b < n; ++b)
    for (std::uint32_t w : bags[b]) {
      if (w >= words)
        throw make_error("chow-liu", "word " + std::to_string(w) + " outside the vocabulary");
      has[w].push_back(static_cast<std::uint32_t>(b));
    }

  // Candidate edges: per word its `candidates` highest-MI partners (ties: lower word).
  const std::size_t keep = std::min(options.candidates, words - 1);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
  std::vector<double> weights;
  std::vector<std::uint32_t> co(words, 0);
  std::vector<std::uint32_t> touched;
  std::vector<std::pair<double, std::uint32_t>> row;
  row.reserve(words);
  // Words by count, most frequent first (ties: lower word): the order in which words that
  // never co-occur with i rank by mutual information (below).
  std::vector<std::uint32_t> by_count(words);
  for (std::uint32_t j = 0; j < words; ++j) by_count[j] = j;
  std::stable_sort(by_count.begin(), by_count.end(), [&](std::uint32_t a, std::uint32_t b) {
    return has[a].size() > has[b].size();
  });
  for (std::uint32_t i = 0; i < words && keep > 0; ++i) {
    touched.clear();
    for (std::uint32_t b : has[i])
      for (std::uint32_t j : bags[b])
        if (co[j]++ == 0) touched.push_back(j);
    row.clear();
    if (options.exhaustive_pairs) {
      // The plain version (the test oracle): every pair, O(V) per word.
      for (std::uint32_t j = 0; j < words; ++j)
        if (j != i) row.emplace_back(mutual_information(n, has[i].size(), has[j].size(), co[j]), j);
    } else {
      // Sparse (Meila's observation for sparse data): the words co-occurring with i, costed
      // one by one, plus the `keep` most frequent words that never co-occur with it - with
      // no co-occurrence the mutual information grows with the other word's count alone, so
      // no other non-co-occurring word can be among i's `keep` strongest partners. O(words
      // seen with i + keep) per word instead of O(V): 100k-word vocabularies train in
      // seconds (the plain version needs 10^10 pairs).
      for (std::uint32_t j : touched)
        if (j != i) row.emplace_back(mutual_information(n, has[i].size(), has[j].size(), co[j]), j);
      // A word never seen has 0 with everyone: its partners are the lowest words, as in the
      // plain version's ties.
      for (std::uint32_t j = 0; has[i].empty() && j < words && row.size() < keep; ++j)
        if (j != i) row.emplace_back(0.0, j);
      std::size_t extra = has[i].empty() ? keep : 0;
      for (std::size_t k = 0; k < by_count.size() && extra < keep; ++k) {
        const std::uint32_t j = by_count[k];
        if (j == i || co[j] > 0) continue;
        row.emplace_back(mutual_information(n, has[i].size(), has[j].size(), 0), j);
        ++extra;
      }
    }
    for (std::uint32_t j : touched) co[j] = 0;
    auto stronger = [](const std::pair<double, std::uint32_t>& a,
                       const std::pair<double, std::uint32_t>& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    };
    if (keep < row.size())
      std::nth_element(row.begin(), row.begin() + static_cast<long>(keep), row.end(), stronger);
    for (std::size_t k = 0; k < keep; ++k) {
      const std::uint32_t j = row[k].second;
      // Each pair once: from the smaller word's row, or from the larger one's when the
      // smaller word did not keep it (checked below by deduplication).
      edges.emplace_back(std::min(i, j), std::max(i, j));
      weights.push_back(row[k].first);
    }
  }
  // Deduplicate (same pair from both rows has the same weight).
  std::vector<std::size_t> order(edges.size());
  for (std::size_t e = 0; e < order.size(); ++e) order[e] = e;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return edges[a] < edges[b]; });

  using Graph =
      boost::adjacency_list<boost::vecS, boost::vecS, boost::undirectedS, boost::no_property,
                            boost::property<boost::edge_weight_t, double>>;
  Graph g(words);
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t e = order[k];
    if (k > 0 && edges[order[k - 1]] == edges[e]) continue;
    // Kruskal finds a minimum spanning tree: negate MI for the maximum one.
    boost::add_edge(edges[e].first, edges[e].second, -weights[e], g);
  }
  std::vector<boost::graph_traits<Graph>::edge_descriptor> mst;
  boost::kruskal_minimum_spanning_tree(g, std::back_inserter(mst));

  std::vector<std::vector<std::uint32_t>> adj(words);
  for (const auto& e : mst) {
    const auto a = static_cast<std::uint32_t>(boost::source(e, g));
    const auto b = static_cast<std::uint32_t>(boost::target(e, g));
    adj[a].push_back(b);
    adj[b].push_back(a);
  }
  for (auto& a : adj) std::sort(a.begin(), a.end());

  ChowLiuTree tree;
  tree.training_bags = n;
  tree.parent.assign(words, -2);
  // Orient from word 0; components it does not reach hang under word 0 by their smallest word.
  for (std::uint32_t start = 0; start < words; ++start) {
    if (tree.parent[start] != -2) continue;
    tree.parent[start] = start == 0 ? -1 : 0;
    std::deque<std::uint32_t> queue{start};
    while (!queue.empty()) {
      const std::uint32_t x = queue.front();
      queue.pop_front();
      for (std::uint32_t y : adj[x])
        if (tree.parent[y] == -2) tree.parent[y] = static_cast<std::int32_t>(x), queue.push_back(y);
    }
  }

  const double a = options.smoothing;
  const double N = static_cast<double>(n);
  tree.p_z.resize(words);
  tree.p_z_given_p.resize(words);
  tree.p_z_given_np.resize(words);
  for (std::uint32_t q = 0; q < words; ++q) {
    const double nq = static_cast<double>(has[q].size());
    tree.p_z[q] = (nq + a) / (N + 2 * a);
    if (tree.parent[q] < 0) {
      tree.p_z_given_p[q] = tree.p_z_given_np[q] = tree.p_z[q];
      continue;
    }
    const auto& hp = has[static_cast<std::size_t>(tree.parent[q])];
    const auto& hq = has[q];
    std::size_t both = 0;
    for (std::size_t x = 0, y = 0; x < hp.size() && y < hq.size();) {
      if (hp[x] < hq[y])
        ++x;
      else if (hq[y] < hp[x])
        ++y;
      else
        ++both, ++x, ++y;
    }
    const double np = static_cast<double>(hp.size());
    const double nb = static_cast<double>(both);
    tree.p_z_given_p[q] = (nb + a) / (np + 2 * a);
    tree.p_z_given_np[q] = (nq - nb + a) / (N - np + 2 * a);
  }
  return tree;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> tree_edges(const ChowLiuTree& tree) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
  for (std::size_t q = 0; q < tree.parent.size(); ++q)
    if (tree.parent[q] >= 0) {
      const auto p = static_cast<std::uint32_t>(tree.parent[q]);
      const auto c = static_cast<std::uint32_t>(q);
      out.emplace_back(std::min(p, c), std::max(p, c));
    }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace seqloc::fabmap
