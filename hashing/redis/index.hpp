#pragma once
// The multi-probe LSH tables of a map kept in a Redis Cluster (`redis:` in the factory),
// for maps past one machine's memory, searched by many clients at once.
//
// Layout: one Redis string per non-empty bucket, key "<prefix>:<table>:<bucket in hex>"
// (no hash tag, so CRC16 spreads the buckets over the cluster's slots and masters), holding
// the records of the frames in that bucket in (sequence, frame) order, each
//   u32 sequence + 1 | u32 frame | the descriptor row (binary: 8 bytes a word; float: 4 a dim)
// little-endian. A zero sequence field is a slot not written yet (the reader skips it).
// "<prefix>:version" says which map and parameters the cluster holds (index_identity());
// "<prefix>:publishing" is the state of an upload in progress (publish.hpp).
//
// A query is the lsh index's (the same keys and probes, hashing/lsh_keys.hpp): the probed
// buckets of every table, plus the version key, as one pipelined batch (one round trip per
// node), re-ranked by the records' own descriptors, so no second trip. Records of
// sequences the client's map does not have (published by a later `map add`) are skipped,
// so a client gives exactly the in-process lsh index's candidates for its own map.
//
// The index still takes the map's sequences (add_sequence): their fingerprints are checked
// against the version key, and the small-map scan and the fewer-than-k fallback of the lsh
// index scan them locally, as lsh does.
//
// Fail-over: a search the cluster cannot answer within `retry` ms throws IndexUnavailable
// (counted in unavailable()); it never returns a partial or stale answer.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hashing/candidate_index.hpp"
#include "hashing/index_spec.hpp"
#include "hashing/lsh_keys.hpp"
#include "hashing/redis/cluster.hpp"

namespace seqloc {

struct RedisIndexParams {
  LshParams lsh;
  std::vector<std::string> nodes;  // HOST:PORT of any cluster nodes
  std::string prefix = "seqloc";   // letters, digits, '-', '_', '.'
  int timeout_ms = 2000;           // connect / read timeout per node
  int retry_ms = 10000;            // a search retries this long before IndexUnavailable
};

// The redis: factory string's parameters (throws naming the string).
RedisIndexParams parse_redis_index_spec(const IndexSpec& spec);

// What the version key holds: the format, the parameters the tables depend on, the
// descriptor, one "sequence ROWS FINGERPRINT" line per sequence, and the map's name.
struct IndexIdentity {
  std::uint32_t tables = 0, key = 0;
  std::uint64_t seed = 0;
  std::string descriptor;  // "binary 256", "float 512"
  std::vector<std::pair<std::uint64_t, std::uint64_t>> sequences;  // rows, fingerprint
  std::string name;
};
std::uint64_t sequence_fingerprint(const DescriptorMatrix& d);
IndexIdentity make_identity(const LshParams& p, const std::vector<const DescriptorMatrix*>& seqs,
                            const std::string& name);
std::string format_identity(const IndexIdentity& id);
// Throws seqloc::Error (naming `where`) on text that is not a version key's.
IndexIdentity parse_identity(const std::string& text, const std::string& where);
// "" when `have` (a client's map) is `held`'s map or a map `held` extends by more
// sequences, with the same parameters; else what differs.
std::string identity_mismatch(const IndexIdentity& held, const IndexIdentity& have);
std::string bucket_key(const std::string& prefix, std::size_t table, std::uint32_t bucket);

class RedisIndex : public CandidateIndex {
 public:
  RedisIndex(RedisIndexParams params, FloatMetric metric);
  ~RedisIndex() override;
  void add_sequence(const DescriptorMatrix& descriptors) override;
  std::vector<Candidate> search(const DescriptorMatrix& query, std::size_t row,
                                std::size_t k) const override;
  std::string name() const override;
  std::size_t size() const override { return frames_; }
  std::size_t memory_bytes() const override { return keys_.memory_bytes(); }
  void build() const override { check(); }
  // Connects and checks the version key: throws IndexUnavailable when the cluster cannot
  // be reached, seqloc::Error when it holds no map, or another map or parameters.
  void check() const override;
  std::size_t last_search_cost() const override { return last_candidates_; }

  // Searches answered IndexUnavailable so far.
  std::size_t unavailable() const { return unavailable_; }
  // The cluster client's counters (zeros before the first connection).
  redis::ClusterStats cluster_stats() const;
  // The masters the client routes to now.
  std::vector<std::string> masters() const;

 private:
  void verify(const std::string& version) const;
  std::vector<Candidate> fallback(const DescriptorMatrix& query, std::size_t row,
                                  std::size_t k) const;

  RedisIndexParams params_;
  FloatMetric metric_;
  LshKeys keys_;
  std::vector<const DescriptorMatrix*> sequences_;
  std::vector<std::uint32_t> first_;
  std::size_t frames_ = 0, dims_ = 0, row_bytes_ = 0;
  ExactScanIndex scan_;
  mutable std::unique_ptr<redis::Cluster> cluster_;
  mutable std::string version_;  // the version key's text last checked against the map
  mutable std::size_t unavailable_ = 0, last_candidates_ = 0;
  mutable std::vector<std::uint32_t> probes_;
  mutable std::vector<std::vector<std::string>> batch_;
  mutable std::vector<std::pair<std::uint32_t, std::uint32_t>> found_;
  mutable std::vector<std::pair<float, std::uint32_t>> found_float_;
  mutable std::vector<std::uint64_t> code_;
  mutable std::vector<float> vec_;
};

}  // namespace seqloc
