#pragma once
// FAISS (Debian's libfaiss-dev 1.7.3) behind the candidate-index interface, for float maps:
// "faiss:FACTORY[,key=value...]" where FACTORY is a FAISS index_factory string (HNSW32,
// IVF1024,Flat, IVF4096,PQ64, OPQ16_64,IVF1024,PQ16, RR256,HNSW32 ...; its comma-separated
// parts are the tokens without '=') and the key=value tokens are seqloc's:
//   ef=N      HNSW efSearch (default 64; raised to the number of vectors fetched)
//   efc=N     HNSW efConstruction (default 40, FAISS's)
//   nprobe=N  IVF lists visited (default 16)
//   train=N   vectors sampled (evenly over the map) to train IVF / PQ / PCA (default 65536)
//   rerank=N  FAISS returns N*k vectors, re-ranked by the exact metric on the map's own
//             vectors (default 2): candidates carry true distances and the order the exact
//             scan would give them, whatever the index stores (PQ codes, a projection)
//   scan=N    maps of at most N frames are scanned exactly (default 2000)
// Built on the first search after add_sequence (so on every map load), with one OpenMP
// thread: FAISS adds to an HNSW graph in parallel in an order that differs run to run, and
// candidates must be the same in every run. Float maps only; cosine is FAISS's inner product
// on normalised copies, L1 FAISS's METRIC_L1 (HNSW / Flat only).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hashing/candidate_index.hpp"

namespace faiss {
struct Index;
}

namespace seqloc {

struct FaissParams {
  std::string factory = "HNSW32";
  std::uint32_t ef = 64, efc = 40, nprobe = 16, rerank = 2;
  std::uint64_t train = 65536, scan = 2000;
};

// "faiss:..." -> parameters; throws seqloc::Error naming the string and the problem (no
// factory string, an unknown or out-of-range parameter). The factory string itself is
// checked when the index is made.
FaissParams parse_faiss_spec(const std::string& text);

class FaissIndex : public CandidateIndex {
 public:
  FaissIndex(FaissParams params, FloatMetric metric);
  ~FaissIndex() override;
  void add_sequence(const DescriptorMatrix& descriptors) override;
  std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                std::size_t k) const override;
  std::string name() const override;
  std::size_t size() const override { return frames_; }
  std::size_t memory_bytes() const override;
  void build() const override;
  std::size_t last_search_cost() const override { return last_cost_; }

 private:
  FrameRef frame_of(std::int64_t id) const;
  std::unique_ptr<faiss::Index> make_index() const;
  void copy_rows(std::size_t first, std::size_t count, std::vector<float>& out) const;

  FaissParams params_;
  FloatMetric metric_;
  std::vector<const DescriptorMatrix*> sequences_;
  std::vector<std::size_t> first_;  // global id of each sequence's first frame
  std::size_t frames_ = 0, dims_ = 0;
  mutable std::unique_ptr<faiss::Index> index_;
  mutable std::size_t index_bytes_ = 0;
  mutable std::size_t last_cost_ = 0;
  mutable std::vector<float> query_;
  mutable std::vector<float> distances_;
  mutable std::vector<std::int64_t> labels_;
  ExactScanIndex scan_;
};

}  // namespace seqloc
