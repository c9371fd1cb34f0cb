#include "hashing/redis/publish.hpp"

#include <chrono>
#include <cstring>
#include <sstream>

#include "hashing/redis/cluster.hpp"
#include "hashing/redis/index.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

struct Publishing {
  std::size_t sequence = 0;
  std::uint64_t rows = 0, fingerprint = 0;
  std::size_t block = 0, done = 0;
};

std::string format_publishing(const Publishing& p) {
  std::ostringstream o;
  o << p.sequence << " " << p.rows << " " << std::hex << p.fingerprint << std::dec << " "
    << p.block << " " << p.done;
  return o.str();
}

bool parse_publishing(const std::string& text, Publishing& p) {
  std::istringstream in(text);
  in >> p.sequence >> p.rows >> std::hex >> p.fingerprint >> std::dec >> p.block >> p.done;
  return !in.fail() && p.block > 0;
}

void expect_ok(const redis::Reply& r, const std::string& where) {
  if (r.is_error()) throw Error(where + ": " + r.str);
}

}  // namespace

PublishReport publish_index(const std::vector<const DescriptorMatrix*>& seqs,
                            const PublishOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  if (seqs.empty()) throw Error("map publish: the map has no sequences");
  // Records hold the rows as stored: packed codes or float32 (before anything is sent, so
  // that --replace does not empty the cluster for a map that cannot be published).
  for (const DescriptorMatrix* d : seqs)
    if (!d->is_binary() && !d->is_float32())
      throw Error("map publish: the map stores its floats as " + d->storage_name() +
                  "; the Redis index holds binary codes or float32 rows (build the map without "
                  "--float16 / --pq to publish it)");
  redis::ClusterOptions co;
  co.seeds = o.nodes;
  co.timeout_ms = o.timeout_ms;
  co.retry_ms = o.retry_ms;
  redis::Cluster cluster(co);
  const std::string where = cluster.describe() + " (prefix '" + o.prefix + "')";
  // ASYNC: a blocking FLUSHALL of a big map outlasts the node timeout, and the replica would
  // be promoted with the old data.
  if (o.replace)
    for (const redis::Reply& r : cluster.run_on_masters({"FLUSHALL", "ASYNC"}))
      expect_ok(r, where + ": FLUSHALL");

  const LshKeys keys(o.lsh, seqs[0]->kind(), seqs[0]->dims(), "map publish");
  const IndexIdentity mine = make_identity(o.lsh, seqs, o.map_name);
  const std::string version_key = o.prefix + ":version", publishing_key = o.prefix + ":publishing";
  const redis::Reply v = cluster.run({"GET", version_key});
  expect_ok(v, where);
  IndexIdentity held = mine;
  held.sequences.clear();
  if (!v.str.empty()) {
    held = parse_identity(v.str, where + ": " + version_key);
    IndexIdentity prefix_of_held = mine;
    prefix_of_held.sequences.resize(std::min(mine.sequences.size(), held.sequences.size()));
    std::string diff = identity_mismatch(held, prefix_of_held);
    if (diff.empty() && held.sequences.size() > mine.sequences.size())
      diff = "it holds " + std::to_string(held.sequences.size()) + " sequences, this map " +
             std::to_string(mine.sequences.size());
    if (!diff.empty())
      throw make_error(where, "the cluster holds another map ('" + held.name + "'): " + diff +
                                  " (--replace empties the cluster first)");
  }
  PublishReport report;
  report.sequences_before = held.sequences.size();

  const std::size_t buckets = std::size_t{1} << o.lsh.key;
  const std::size_t record = 8 + seqs[0]->row_bytes();
  for (std::size_t s = held.sequences.size(); s < seqs.size(); ++s) {
    const DescriptorMatrix& d = *seqs[s];
    Publishing state{s, d.rows(), mine.sequences[s].second, 0, 0};
    const redis::Reply pr = cluster.run({"GET", publishing_key});
    expect_ok(pr, where);
    Publishing old;
    if (!pr.str.empty() && parse_publishing(pr.str, old) && old.sequence >= s) {
      if (old.sequence != s || old.rows != state.rows || old.fingerprint != state.fingerprint)
        throw make_error(where, "the cluster holds an interrupted upload of another sequence " +
                                    std::to_string(old.sequence) + " (" + std::to_string(old.rows) +
                                    " frames); --replace empties the cluster first");
      state = old;
      report.resumed = true;
    } else {
      // About batch_records records a batch; written down so that a re-run cuts the same.
      state.block = std::max<std::size_t>(
          1, std::min(buckets, o.batch_records * buckets / std::max<std::size_t>(1, d.rows())));
      expect_ok(cluster.run({"SET", publishing_key, format_publishing(state)}), where);
    }
    const std::size_t blocks = (buckets + state.block - 1) / state.block;
    const std::size_t batches = o.lsh.tables * blocks;
    for (std::size_t t = 0; t < o.lsh.tables; ++t) {
      if ((t + 1) * blocks <= state.done) continue;  // this table is up already
      // Records of earlier sequences per bucket (where this one's start), and this
      // sequence's frames sorted by bucket (counting sort, frames in order).
      std::vector<std::uint32_t> prior(buckets, 0), offsets(buckets + 1, 0), ids(d.rows());
      for (std::size_t e = 0; e < s; ++e)
        for (std::size_t j = 0; j < seqs[e]->rows(); ++j) ++prior[keys.key(*seqs[e], j, t)];
      std::vector<std::uint32_t> key_of(d.rows());
      for (std::size_t j = 0; j < d.rows(); ++j) ++offsets[(key_of[j] = keys.key(d, j, t)) + 1];
      for (std::size_t b = 0; b < buckets; ++b) offsets[b + 1] += offsets[b];
      std::vector<std::uint32_t> next(offsets.begin(), offsets.end() - 1);
      for (std::size_t j = 0; j < d.rows(); ++j) ids[next[key_of[j]]++] = static_cast<std::uint32_t>(j);

      for (std::size_t blk = 0; blk < blocks; ++blk) {
        const std::size_t batch = t * blocks + blk;
        if (batch < state.done) continue;
        std::vector<std::vector<std::string>> cmds;
        const std::size_t lo = blk * state.block, hi = std::min(buckets, lo + state.block);
        for (std::size_t b = lo; b < hi; ++b) {
          const std::size_t n = offsets[b + 1] - offsets[b];
          if (n == 0) continue;
          std::string value(n * record, '\0');
          for (std::size_t i = 0; i < n; ++i) {
            const std::uint32_t frame = ids[offsets[b] + i];
            const auto seq1 = static_cast<std::uint32_t>(s + 1);
            char* rec = value.data() + i * record;
            std::memcpy(rec, &seq1, 4);
            std::memcpy(rec + 4, &frame, 4);
            std::memcpy(rec + 8,
                        d.is_binary() ? static_cast<const void*>(d.code(frame))
                                      : static_cast<const void*>(d.vec(frame)),
                        record - 8);
          }
          report.records += n;
          report.bytes += static_cast<double>(value.size());
          cmds.push_back({"SETRANGE", bucket_key(o.prefix, t, static_cast<std::uint32_t>(b)),
                          std::to_string(std::size_t{prior[b]} * record), std::move(value)});
        }
        for (const redis::Reply& r : cluster.run(cmds)) expect_ok(r, where + ": SETRANGE");
        state.done = batch + 1;
        expect_ok(cluster.run({"SET", publishing_key, format_publishing(state)}), where);
        ++report.batches;
        if (o.progress) o.progress({s, seqs.size(), state.done, batches, report.records});
      }
    }
    held.sequences.push_back(mine.sequences[s]);
    held.name = o.map_name;
    held.descriptor = mine.descriptor;
    expect_ok(cluster.run({"SET", version_key, format_identity(held)}), where);
    expect_ok(cluster.run({"DEL", publishing_key}), where);
    ++report.sequences_published;
  }
  // Every master's replica has the writes (1 replica, up to 5 s; the read timeout is longer).
  for (const redis::Reply& r : cluster.run_on_masters({"WAIT", "1", "5000"})) {
    ++report.masters;
    if (r.type == redis::Reply::Type::Integer && r.integer >= 1) ++report.replicas_acked;
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

}  // namespace seqloc
