#pragma once
// Randomized kd-trees (Silpa-Anan and Hartley, as in FLANN's KDTreeIndex) for float
// descriptors of 256 to 4096 dimensions: `trees` trees, each splitting at the mean of one
// of the 5 highest-variance dimensions (estimated on up to 100 sampled vectors) chosen at
// random; one best-bin-first search over all trees stops after `checks` vectors, and the
// vectors it looked at are ranked by the configured metric (the tree itself is built for
// L2; for cosine that is right on normalised descriptors, as NetVLAD's are).
//
// Why kd-trees, measured on this machine (100k x 512 random unit vectors, queries a map
// vector plus noise of norm 0.5, exact scan 58 ms per query):
//   FLANN kd-tree, 4 trees       build 2.5 s   checks 128: 0.17 ms, recall@1 0.935
//                                              checks 512: 0.59 ms, recall@1 1.000
//   hnswlib HNSW M 16, efC 100   build 119 s (1 thread)  ef 64: 1.0 ms, recall@1 0.77
//   FAISS IVF-Flat, 632 lists    build 107 s   nprobe 32: 5.0 ms, recall@1 0.985
// HNSW and IVF cost 40-50x the build time (a 1M map would take half an hour to load) and
// answer slower at lower recall on these descriptors. FLANN's trees themselves are not
// used because they shuffle with std::random_device (kdtree_index.h), so the candidates
// would differ run to run: the same trees are written here with a seeded PRNG.
//
// float16 maps (DescriptorMatrix::is_float16) are indexed in place: split values are read as
// float16 -> float32 and the vectors a search looks at are decoded before they are costed, so
// the trees and answers are those of the decoded (float32) map; no float32 copy is made.
//
// Rebuilt, not saved: the trees are built on the first search after add_sequence (so on
// every map load). FLANN's equivalent took 2.5 s at 100k x 512; this one at 1M is not
// measured yet.
#include <cstdint>
#include <vector>

#include "hashing/candidate_index.hpp"

namespace seqloc {

struct KdTreeParams {
  std::uint32_t trees = 4;
  std::uint32_t checks = 256;  // vectors costed per query
  std::uint32_t leaf = 8;      // at most this many vectors per leaf
  std::uint64_t seed = 1;
  std::uint64_t scan = 2000;  // scan every frame of a map this small
};

class KdTreeIndex : public CandidateIndex {
 public:
  KdTreeIndex(KdTreeParams params, FloatMetric metric);
  void add_sequence(const DescriptorMatrix& descriptors) override;
  std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                std::size_t k) const override;
  std::string name() const override;
  std::size_t size() const override { return frames_; }
  std::size_t memory_bytes() const override;
  void build() const override;
  std::size_t last_search_cost() const override { return last_cost_; }

 private:
  struct Node {
    std::int32_t dim = -1;  // -1: a leaf of ids [begin, end)
    float split = 0;
    std::uint32_t a = 0, b = 0;  // children (inner node) or begin, end (leaf)
  };
  struct Tree {
    std::vector<Node> nodes;
    std::vector<std::uint32_t> ids;
  };
  std::uint32_t divide(Tree& tree, std::uint32_t begin, std::uint32_t end,
                       std::uint64_t& rng_state) const;
  FrameRef frame_of(std::uint32_t id) const;

  KdTreeParams params_;
  FloatMetric metric_;
  std::vector<const DescriptorMatrix*> sequences_;
  std::vector<std::uint32_t> first_;
  // Component `d` of map vector `id`, and the vector as float32 (decoded into `buf` when
  // the map is float16).
  float component(std::uint32_t id, std::size_t d) const;
  const float* vector_of(std::uint32_t id, std::vector<float>& buf) const;

  std::vector<const void*> rows_;  // every map vector by global id (float or float16 rows)
  bool half_ = false;              // the map's rows are float16
  const PqCodebook* pq_ = nullptr;  // or PQ codes of this codebook (shared by every sequence)
  std::size_t frames_ = 0, dims_ = 0;
  mutable bool built_ = false;
  mutable std::vector<Tree> trees_;
  mutable std::vector<std::uint32_t> seen_;
  mutable std::uint32_t stamp_ = 0;
  mutable std::size_t last_cost_ = 0;
  ExactScanIndex scan_;
};

}  // namespace seqloc
