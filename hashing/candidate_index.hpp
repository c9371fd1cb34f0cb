#pragma once
// The candidate index: given a query descriptor, the k map frames nearest to it, over
// every sequence of the map. The graph search asks it when it starts, when it is lost,
// and (by config) every few queries, for relocalization candidates. One interface, many
// implementations (the FAISS model): the exact scan here is the baseline every
// approximate index is measured against.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "features/distance.hpp"
#include "features/frame_ref.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/error.hpp"

namespace seqloc {

// A search an index kept outside the process (a Redis Cluster) could not answer now: its
// nodes were unreachable, or a fail-over had not finished, for longer than the index's
// retry budget. The Localizer answers that query without candidates and counts it.
class IndexUnavailable : public Error {
 public:
  using Error::Error;
};

struct Candidate {
  FrameRef frame;
  float distance = 0;  // Hamming bits, or the float metric
};

class CandidateIndex {
 public:
  virtual ~CandidateIndex() = default;
  // Adds a sequence (its descriptors must outlive the index); sequences are numbered in
  // the order added.
  virtual void add_sequence(const DescriptorMatrix& descriptors) = 0;
  // The k nearest frames to row `row` of `query`, nearest first, ties by (sequence, frame).
  // Fewer when the map holds fewer frames; none for an empty map. Throws seqloc::Error on
  // a descriptor of another kind or size than the map's.
  virtual std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                        std::size_t k) const = 0;
  virtual std::string name() const = 0;
  virtual std::size_t size() const = 0;
  // Bytes the index holds beside the map's descriptors (tables, graphs, scratch).
  virtual std::size_t memory_bytes() const { return 0; }
  // Builds what add_sequence left for later (hashed indices build on the first search
  // otherwise); a no-op for indices that build as they add.
  virtual void build() const {}
  // Checks what the index depends on outside this process, after the sequences are added
  // (a cluster's published map: reachable, the same map and parameters); throws
  // seqloc::Error saying what differs. A no-op for in-process indices.
  virtual void check() const {}
  // Map frames whose distance the last search computed (the whole map for a scan).
  virtual std::size_t last_search_cost() const { return size(); }
};

// Every frame of every sequence: the distance kernels of features/ and a top-k selection.
class ExactScanIndex : public CandidateIndex {
 public:
  explicit ExactScanIndex(FloatMetric metric = FloatMetric::L2) : metric_(metric) {}
  void add_sequence(const DescriptorMatrix& descriptors) override;
  std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                std::size_t k) const override;
  std::string name() const override { return "exact"; }
  std::size_t size() const override { return frames_; }

 private:
  FloatMetric metric_;
  std::vector<const DescriptorMatrix*> sequences_;
  std::size_t frames_ = 0;
  mutable std::vector<std::uint32_t> hamming_;
  mutable std::vector<std::pair<std::uint32_t, std::uint32_t>> kept_;
  mutable std::vector<float> floats_;
  mutable std::vector<Candidate> pool_;
};

// From a short config string in the style of FAISS's index factory (hashing/factory.cpp):
//   "auto"                                        chosen by the map (hashing/auto_index.hpp)
//   "exact"                                       every frame (binary or float)
//   "lsh:tables=6,key=12,probe=1,seed=1,scan=2000" multi-probe LSH (binary codes; floats
//                                                 through sign random projections)
//   "kdtree:trees=4,checks=256,leaf=8,seed=1,scan=2000" randomized kd-trees, float vectors
//   "redis:nodes=HOST:PORT+HOST:PORT,prefix=seqloc,tables=6,key=12,probe=1,seed=1,scan=2000,
//    timeout=2000,retry=10000"  the lsh tables kept in a Redis Cluster (hashing/redis/index.hpp;
//    only in builds with hiredis; nodes required)
//   "faiss:HNSW32,ef=64"  FAISS index_factory strings (hashing/faiss_index.hpp; float maps;
//    only in builds with FAISS)
// Parameters may be left out (the values shown are the defaults). Throws seqloc::Error
// naming the string and the problem.
std::unique_ptr<CandidateIndex> make_candidate_index(const std::string& spec, FloatMetric metric);

}  // namespace seqloc
