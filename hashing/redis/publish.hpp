#pragma once
// Uploading a map's LSH tables to a Redis Cluster (`seqloc map publish`), in the layout of
// hashing/redis/index.hpp.
//
// Batched: one sequence at a time, one table at a time, a block of buckets a batch (about
// `batch_records` records), each bucket's records of the sequence written with one
// SETRANGE at the offset its earlier sequences' records end (counted from the local map,
// so nothing is read back), so every write is idempotent.
// Resumable: "<prefix>:publishing" holds the sequence being uploaded (frames,
// fingerprint), the block size and the batches done, written after each batch; a re-run
// of an interrupted upload skips the batches done and finishes it. When a sequence is
// complete it is appended to "<prefix>:version" and the publishing key removed, so a
// published map grows by the new sequences only (`map add` publishes just those).
// At the end WAIT asks each master's replica to have everything.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "hashing/lsh_keys.hpp"
#include "io/descriptor_matrix.hpp"

namespace seqloc {

struct PublishProgress {
  std::size_t sequence = 0, sequences = 0;
  std::size_t batch = 0, batches = 0;  // of this sequence
  std::size_t records = 0;             // written so far (this run)
};

struct PublishOptions {
  std::vector<std::string> nodes;
  std::string prefix = "seqloc";
  LshParams lsh;  // tables, key, seed (probe and scan are the clients')
  std::string map_name;
  std::size_t batch_records = 200'000;
  bool replace = false;  // FLUSHALL ASYNC every master first: the cluster holds only this map
  int timeout_ms = 10'000, retry_ms = 30'000;
  // Called after every batch; an exception from it stops the upload (as a crash would),
  // and a re-run resumes it.
  std::function<void(const PublishProgress&)> progress;
};

struct PublishReport {
  std::size_t sequences_before = 0;  // already published when it started
  std::size_t sequences_published = 0;
  bool resumed = false;  // finished an interrupted upload
  std::size_t records = 0, batches = 0;
  double bytes = 0, seconds = 0;
  std::size_t replicas_acked = 0, masters = 0;  // WAIT at the end
};

// Throws seqloc::Error when the cluster holds another map or other parameters (unless
// `replace`), IndexUnavailable-like redis::ClusterUnavailable when it cannot be reached.
PublishReport publish_index(const std::vector<const DescriptorMatrix*>& sequences,
                            const PublishOptions& options);

}  // namespace seqloc
