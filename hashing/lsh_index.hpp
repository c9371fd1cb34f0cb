#pragma once
// Multi-probe bit-sampling LSH over binary codes (paper 000's relocalization): `tables`
// hash tables, each keyed by `key` bits of the code drawn once from a seeded PRNG; a query
// looks in its own bucket of every table and, with probe = 1 (2), also in the buckets whose
// key differs in one bit (one or two bits). The candidates found are re-ranked by their
// exact Hamming distance, so distances, order and ties (sequence, frame) follow the
// interface; only *which* frames are looked at is approximate. Float vectors are keyed by
// sign random projections instead (hashing/lsh_keys.hpp) and re-ranked by the float metric.
// The keys are shared with the Redis Cluster index (hashing/redis/index.hpp), which gives
// the same candidates from tables kept in a cluster.
//
// Why not FLANN's LshIndex: it draws each table's bits from std::random_device
// (lsh_table.h), with no way to pass a seed short of re-implementing its tables, so two
// runs give other candidates. The same scheme is written here with a seeded PRNG.
// FLANN's LshIndex measured 0.023 ms per query at 100k x 256 bits, 95% recall@1 (tables 6,
// key 12, probe 1; shared/docs/descriptors.md). A head-to-head run of this index against
// it on the same data is still to be done (`seqloc bench hashing` is not written yet); the
// tests measure recall only (100% recall@10 at 40k frames, 16 bits flipped).
// Buckets are one flat array per table (counting sort by key, CSR offsets), not a hash
// map of vectors: probing a bucket is two loads and a contiguous run of frame ids.
//
// Rebuilt, not saved: the tables are built from the map's codes on the first search after
// add_sequence (a map load therefore rebuilds them): one pass over the codes per table
// plus a counting sort. The build time at 1M frames is not measured yet.
//
// Small maps: with at most `scan` frames (default 2000) the search scans every frame, which
// is then as fast as probing and exact. When the probes find fewer than k frames the
// search also falls back to the exact scan, so k frames come back whenever the map has them.
#include <cstdint>
#include <vector>

#include "hashing/candidate_index.hpp"
#include "hashing/lsh_keys.hpp"

namespace seqloc {

class LshIndex : public CandidateIndex {
 public:
  explicit LshIndex(LshParams params, FloatMetric metric = FloatMetric::L2);
  void add_sequence(const DescriptorMatrix& descriptors) override;
  std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                std::size_t k) const override;
  std::string name() const override;
  std::size_t size() const override { return frames_; }
  std::size_t memory_bytes() const override;
  void build() const override;

  std::size_t last_search_cost() const override { return last_candidates_; }

 private:
  void check_query(const DescriptorMatrix& query) const;
  FrameRef frame_of(std::uint32_t id) const;

  LshParams params_;
  FloatMetric metric_;
  LshKeys keys_;
  std::vector<const DescriptorMatrix*> sequences_;
  std::vector<std::uint32_t> first_;  // global id of each sequence's frame 0, and the total
  std::size_t frames_ = 0;
  std::size_t bits_ = 0, words_ = 0;  // bits: code bits or float dimensions
  // Per table, built lazily: CSR offsets (2^key + 1) and the global frame ids sorted by key.
  mutable bool built_ = false;
  mutable std::vector<std::vector<std::uint32_t>> offsets_, ids_;
  // Search scratch: the stamp of the last search that looked at each frame.
  mutable std::vector<std::uint32_t> seen_;
  mutable std::uint32_t stamp_ = 0;
  mutable std::vector<std::pair<std::uint32_t, std::uint32_t>> found_;  // (distance, id)
  mutable std::vector<std::pair<float, std::uint32_t>> found_float_;
  mutable std::vector<std::uint32_t> probes_;
  mutable std::size_t last_candidates_ = 0;
  ExactScanIndex scan_;
};

}  // namespace seqloc
