#include "hashing/kdtree_index.hpp"

#include <algorithm>
#include <numeric>
#include <queue>

#include "io/error.hpp"
#include "io/npy.hpp"
#include "io/splitmix.hpp"

namespace seqloc {

namespace {

std::uint64_t next(std::uint64_t& s) { return splitmix64(s); }

struct Branch {
  float bound;  // squared distance lower bound (approximate, as in FLANN)
  std::uint32_t tree, node;
  bool operator>(const Branch& o) const {
    if (bound != o.bound) return bound > o.bound;
    return tree != o.tree ? tree > o.tree : node > o.node;
  }
};

}  // namespace

KdTreeIndex::KdTreeIndex(KdTreeParams params, FloatMetric metric)
    : params_(params), metric_(metric), scan_(metric) {
  if (params_.trees == 0 || params_.checks == 0 || params_.leaf == 0)
    throw Error("kdtree index: trees, checks and leaf must be >= 1");
  first_.push_back(0);
}

std::string KdTreeIndex::name() const {
  return "kdtree:trees=" + std::to_string(params_.trees) +
         ",checks=" + std::to_string(params_.checks) + ",leaf=" + std::to_string(params_.leaf) +
         ",seed=" + std::to_string(params_.seed) + ",scan=" + std::to_string(params_.scan);
}

void KdTreeIndex::add_sequence(const DescriptorMatrix& d) {
  if (d.is_binary())
    throw Error("kdtree index: it indexes float vectors, the map holds binary " +
                std::to_string(d.dims()) + "-bit codes (use exact or lsh for binary codes)");
  if (!sequences_.empty() && d.dims() != dims_)
    throw Error("kdtree index: sequence of float " + std::to_string(d.dims()) +
                " does not match the index's float " + std::to_string(dims_));
  if (!sequences_.empty() && d.storage_name() != sequences_[0]->storage_name())
    throw Error("kdtree index: a " + d.storage_name() + " sequence in a map of " +
                sequences_[0]->storage_name() + " sequences");
  if (!sequences_.empty() && d.is_pq() && *d.pq_codebook() != *pq_)
    throw Error("kdtree index: a sequence of PQ codes of another codebook than the map's");
  half_ = d.is_float16();
  pq_ = d.pq_codebook().get();
  if (frames_ + d.rows() > 0xFFFFFFFFu) throw Error("kdtree index: more than 2^32 frames");
  dims_ = d.dims();
  sequences_.push_back(&d);
  for (std::size_t j = 0; j < d.rows(); ++j)
    rows_.push_back(pq_ ? static_cast<const void*>(d.pq_code(j))
                    : half_ ? static_cast<const void*>(d.half_vec(j))
                            : static_cast<const void*>(d.vec(j)));
  frames_ += d.rows();
  first_.push_back(static_cast<std::uint32_t>(frames_));
  scan_.add_sequence(d);
  built_ = false;
}

float KdTreeIndex::component(std::uint32_t id, std::size_t d) const {
  if (pq_) return pq_->component(static_cast<const std::uint8_t*>(rows_[id]), d);
  if (half_) return half_to_float(static_cast<const std::uint16_t*>(rows_[id])[d]);
  return static_cast<const float*>(rows_[id])[d];
}

const float* KdTreeIndex::vector_of(std::uint32_t id, std::vector<float>& buf) const {
  if (!half_ && !pq_) return static_cast<const float*>(rows_[id]);
  buf.resize(dims_);
  if (pq_) {
    pq_->decode(static_cast<const std::uint8_t*>(rows_[id]), buf.data());
    return buf.data();
  }
  float16_to_float32(static_cast<const std::uint16_t*>(rows_[id]), buf.data(), dims_);
  return buf.data();
}

std::uint32_t KdTreeIndex::divide(Tree& tree, std::uint32_t begin, std::uint32_t end,
                                  std::uint64_t& rng) const {
  const auto at = static_cast<std::uint32_t>(tree.nodes.size());
  tree.nodes.emplace_back();
  if (end - begin <= params_.leaf) {
    tree.nodes[at].a = begin, tree.nodes[at].b = end;
    return at;
  }
  // Mean and variance per dimension over up to 100 vectors sampled from the range.
  const std::uint32_t n = end - begin, samples = std::min<std::uint32_t>(n, 100);
  std::vector<double> mean(dims_, 0), var(dims_, 0);
  std::vector<float> buf;
  for (std::uint32_t s = 0; s < samples; ++s) {
    const float* v = vector_of(tree.ids[begin + (samples == n ? s : next(rng) % n)], buf);
    for (std::size_t d = 0; d < dims_; ++d) mean[d] += v[d], var[d] += double(v[d]) * v[d];
  }
  std::vector<std::uint32_t> order(dims_);
  for (std::size_t d = 0; d < dims_; ++d) {
    mean[d] /= samples;
    var[d] = var[d] / samples - mean[d] * mean[d];
  }
  std::iota(order.begin(), order.end(), 0u);
  const std::size_t top = std::min<std::size_t>(5, dims_);
  std::partial_sort(
      order.begin(), order.begin() + static_cast<std::ptrdiff_t>(top), order.end(),
      [&](std::uint32_t x, std::uint32_t y) { return var[x] != var[y] ? var[x] > var[y] : x < y; });
  const std::uint32_t dim = order[next(rng) % top];
  const auto split = static_cast<float>(mean[dim]);
  auto* ids = tree.ids.data();
  std::uint32_t mid = static_cast<std::uint32_t>(
      std::stable_partition(ids + begin, ids + end,
                            [&](std::uint32_t id) { return component(id, dim) < split; }) -
      ids);
  if (mid == begin || mid == end) mid = begin + n / 2;  // all equal along dim: halve
  tree.nodes[at].dim = static_cast<std::int32_t>(dim);
  tree.nodes[at].split = split;
  const std::uint32_t left = divide(tree, begin, mid, rng);
  const std::uint32_t right = divide(tree, mid, end, rng);
  tree.nodes[at].a = left, tree.nodes[at].b = right;
  return at;
}

void KdTreeIndex::build() const {
  // Up to `scan` frames the search scans them and never reads the trees: none are built.
  if (built_ || frames_ <= params_.scan) return;
  trees_.assign(params_.trees, {});
  for (std::uint32_t t = 0; t < params_.trees; ++t) {
    std::uint64_t rng = params_.seed * 0x100000001B3ull + t;
    Tree& tree = trees_[t];
    tree.ids.resize(frames_);
    std::iota(tree.ids.begin(), tree.ids.end(), 0u);
    tree.nodes.reserve(2 * frames_ / params_.leaf + 2);
    if (frames_ > 0) divide(tree, 0, static_cast<std::uint32_t>(frames_), rng);
  }
  seen_.assign(frames_, 0);
  stamp_ = 0;
  built_ = true;
}

std::size_t KdTreeIndex::memory_bytes() const {
  std::size_t bytes = rows_.capacity() * sizeof(const void*) + seen_.capacity() * 4;
  for (const Tree& t : trees_) bytes += t.nodes.capacity() * sizeof(Node) + t.ids.capacity() * 4;
  return bytes;
}

FrameRef KdTreeIndex::frame_of(std::uint32_t id) const {
  const auto t = static_cast<std::uint32_t>(std::upper_bound(first_.begin(), first_.end(), id) -
                                            first_.begin() - 1);
  return FrameRef{t, id - first_[t]};
}

std::vector<Candidate> KdTreeIndex::search(const DescriptorMatrix& query, std::size_t row,
                                           std::size_t k) const {
  if (frames_ == 0 || k == 0) return {};
  if (query.is_binary() || query.dims() != dims_)
    throw Error("kdtree index: query is " + to_string(query.kind()) + " " +
                std::to_string(query.dims()) + ", the map holds float " + std::to_string(dims_));
  k = std::min(k, frames_);
  if (frames_ <= params_.scan) {
    last_cost_ = frames_;
    return scan_.search(query, row, k);
  }
  build();
  std::vector<float> qbuf, vbuf;
  const float* q = float_row(query, row, qbuf);
  if (++stamp_ == 0) {
    std::fill(seen_.begin(), seen_.end(), 0);
    stamp_ = 1;
  }
  std::vector<Candidate> found;
  std::priority_queue<Branch, std::vector<Branch>, std::greater<Branch>> heap;
  for (std::uint32_t t = 0; t < trees_.size(); ++t) heap.push({0.0f, t, 0});
  std::size_t checked = 0;
  while (!heap.empty() && checked < params_.checks) {
    const Branch b = heap.top();
    heap.pop();
    const Tree& tree = trees_[b.tree];
    std::uint32_t at = b.node;
    while (tree.nodes[at].dim >= 0) {  // down to a leaf, the far sides into the heap
      const Node& n = tree.nodes[at];
      const float diff = q[n.dim] - n.split;
      const std::uint32_t near = diff < 0 ? n.a : n.b, far = diff < 0 ? n.b : n.a;
      heap.push({b.bound + diff * diff, b.tree, far});
      at = near;
    }
    for (std::uint32_t i = tree.nodes[at].a; i < tree.nodes[at].b; ++i) {
      const std::uint32_t id = tree.ids[i];
      if (seen_[id] == stamp_) continue;
      seen_[id] = stamp_;
      ++checked;
      found.push_back({frame_of(id), float_distance(q, vector_of(id, vbuf), dims_, metric_)});
    }
  }
  last_cost_ = checked;
  if (found.size() < k) {
    last_cost_ = frames_;
    return scan_.search(query, row, k);
  }
  auto better = [](const Candidate& x, const Candidate& y) {
    return x.distance != y.distance ? x.distance < y.distance : x.frame < y.frame;
  };
  std::partial_sort(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(k), found.end(),
                    better);
  found.resize(k);
  return found;
}

}  // namespace seqloc
