#pragma once
// "auto": the candidate index chosen by the map it indexes (the shipped default). Small maps
// are scanned exactly (the answers of the exact scan, unchanged); big ones get an
// approximate index sized to them:
//   binary codes, more than 20k frames: multi-probe LSH whose key bits grow with the frame
//     count (the settings `seqloc bench hashing` measured at 10k, 100k and 1M frames:
//     recall@10 of the exact nearest >= 0.95);
//   float vectors, more than 2^24 floats (64 MB: a scan of about 5 ms a query) and more than
//     2000 frames: the seeded kd-trees (hashing/kdtree_index.hpp), 256 checks up to 300k
//     frames, 1024 above (recall falls with the map: 0.90 at 10^6 x 512 with 256). FAISS
//     (faiss:...) is there by string but not chosen: its HNSW build is far slower here
//     (auto_index.cpp says the numbers).
// The choice is made when the sequences are known (name() says it: "auto -> ..."), built on
// first use like the index it chose.
#include <memory>
#include <string>
#include <vector>

#include "hashing/candidate_index.hpp"

namespace seqloc {

// The factory string "auto" picks for a map of `frames` frames of `kind` and `dims`
// (`pq_codes`: float descriptors stored as PQ codes, scanned exactly at any size).
std::string auto_index_spec(DescriptorKind kind, std::size_t dims, std::size_t frames,
                            bool pq_codes = false);

class AutoIndex : public CandidateIndex {
 public:
  explicit AutoIndex(FloatMetric metric) : metric_(metric) {}
  void add_sequence(const DescriptorMatrix& descriptors) override;
  std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                std::size_t k) const override;
  // "auto -> CHOSEN" (CHOSEN: the chosen index's own name), "auto" for an empty map.
  std::string name() const override;
  std::size_t size() const override { return frames_; }
  std::size_t memory_bytes() const override;
  void build() const override;
  void check() const override;
  std::size_t last_search_cost() const override;
  // The chosen index's factory string ("" while the map is empty).
  std::string chosen() const;

 private:
  const CandidateIndex& inner() const;

  FloatMetric metric_;
  std::vector<const DescriptorMatrix*> sequences_;
  std::size_t frames_ = 0;
  mutable std::unique_ptr<CandidateIndex> inner_;
};

}  // namespace seqloc
