#pragma once
// The keys of the multi-probe LSH tables, shared by the in-process index (lsh_index) and
// the Redis Cluster one (redis/index), so that both put every frame in the same buckets
// and probe the same buckets for a query: the same map, parameters and seed give the same
// candidates wherever the tables are kept.
//
// Binary codes: each table's key is `key` bits of the code, drawn once from a seeded
// PRNG (bit sampling). Float vectors: each key bit is the sign of the vector's dot product
// with a seeded random normal direction (sign random projections, Charikar 2002), so
// vectors at a small angle share keys; the candidates are re-ranked by the float metric.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "io/descriptor_matrix.hpp"

namespace seqloc {

struct LshParams {
  std::uint32_t tables = 6;
  std::uint32_t key = 12;   // bits per key: 2^key buckets per table
  std::uint32_t probe = 1;  // 0, 1 or 2: Hamming radius of the probed keys
  std::uint64_t seed = 1;
  std::uint64_t scan = 2000;  // scan every frame of a map this small
};

class LshKeys {
 public:
  LshKeys() = default;
  // Throws seqloc::Error (prefixed `what`) when the key is longer than a binary code.
  LshKeys(const LshParams& params, DescriptorKind kind, std::size_t dims, const char* what);
  bool ready() const { return dims_ != 0; }
  DescriptorKind kind() const { return kind_; }
  std::size_t dims() const { return dims_; }
  // The key of row `row` of `m` (kind and size checked by the caller) in table `table`.
  std::uint32_t key(const DescriptorMatrix& m, std::size_t row, std::size_t table) const;
  // The buckets a query with key `key` probes, own bucket first (probe 0, 1 or 2).
  void probes(std::uint32_t key, std::vector<std::uint32_t>& out) const;
  std::size_t memory_bytes() const;

 private:
  LshParams params_;
  DescriptorKind kind_ = DescriptorKind::Binary;
  std::size_t dims_ = 0;
  std::vector<std::vector<std::uint16_t>> positions_;  // binary: per table, key bit positions
  std::vector<float> directions_;  // float: tables x key x dims projection directions
};

}  // namespace seqloc
