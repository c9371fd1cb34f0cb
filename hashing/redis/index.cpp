#include "hashing/redis/index.hpp"

#include <algorithm>
#include <cstring>
#include <sstream>

#include "io/error.hpp"

namespace seqloc {

namespace {

constexpr const char* kFormat = "seqloc-redis-index 1";

std::string descriptor_of(DescriptorKind kind, std::size_t dims) {
  return std::string(kind == DescriptorKind::Binary ? "binary " : "float ") + std::to_string(dims);
}

std::uint32_t read_u32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;  // the records are little-endian, as this machine (x86-64)
}

}  // namespace

RedisIndexParams parse_redis_index_spec(const IndexSpec& spec) {
  spec.allow_only({"nodes", "prefix", "tables", "key", "probe", "seed", "scan", "timeout", "retry"});
  RedisIndexParams p;
  LshParams& l = p.lsh;
  l.tables = static_cast<std::uint32_t>(spec.get("tables", l.tables, 1, 64));
  l.key = static_cast<std::uint32_t>(spec.get("key", l.key, 1, 24));
  l.probe = static_cast<std::uint32_t>(spec.get("probe", l.probe, 0, 2));
  l.seed = spec.get("seed", l.seed, 0, ~std::uint64_t{0});
  l.scan = spec.get("scan", l.scan, 0, ~std::uint64_t{0});
  p.timeout_ms = static_cast<int>(spec.get("timeout", 2000, 1, 600'000));
  p.retry_ms = static_cast<int>(spec.get("retry", 10000, 0, 3'600'000));
  const std::string where = "candidate index '" + spec.text + "'";
  const std::string nodes = spec.text_of("nodes", "");
  if (nodes.empty())
    throw make_error(where, "redis needs nodes=HOST:PORT[+HOST:PORT...] (any nodes of the cluster)");
  p.nodes = redis::parse_node_list(nodes, where);
  p.prefix = spec.text_of("prefix", p.prefix);
  if (p.prefix.empty() || p.prefix.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                                     "0123456789-_.") != std::string::npos)
    throw make_error(where, "prefix must be letters, digits, '-', '_' or '.', got '" + p.prefix + "'");
  return p;
}

std::uint64_t sequence_fingerprint(const DescriptorMatrix& d) {
  // FNV-1a over the rows' bytes, 8 bytes a step (the rows of both kinds are whole 4- or
  // 8-byte units), with the shape mixed in.
  std::uint64_t h = 1469598103934665603ull ^ (d.rows() * 0x9E3779B97F4A7C15ull) ^ d.dims();
  const auto* bytes = static_cast<const unsigned char*>(d.data());
  const std::size_t n = d.size_bytes();
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    std::uint64_t w;
    std::memcpy(&w, bytes + i, 8);
    h = (h ^ w) * 1099511628211ull;
  }
  for (; i < n; ++i) h = (h ^ bytes[i]) * 1099511628211ull;
  return h;
}

IndexIdentity make_identity(const LshParams& p, const std::vector<const DescriptorMatrix*>& seqs,
                            const std::string& name) {
  IndexIdentity id;
  id.tables = p.tables;
  id.key = p.key;
  id.seed = p.seed;
  if (!seqs.empty()) id.descriptor = descriptor_of(seqs[0]->kind(), seqs[0]->dims());
  for (const DescriptorMatrix* s : seqs) id.sequences.push_back({s->rows(), sequence_fingerprint(*s)});
  id.name = name;
  return id;
}

std::string format_identity(const IndexIdentity& id) {
  std::ostringstream o;
  o << kFormat << "\ntables " << id.tables << " key " << id.key << " seed " << id.seed
    << "\ndescriptor " << id.descriptor << "\n";
  for (const auto& [rows, fp] : id.sequences) o << "sequence " << rows << " " << std::hex << fp << std::dec << "\n";
  o << "name " << id.name << "\n";
  return o.str();
}

IndexIdentity parse_identity(const std::string& text, const std::string& where) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line != kFormat)
    throw make_error(where, "not a seqloc index version (first line '" + line + "')");
  IndexIdentity id;
  while (std::getline(in, line)) {
    std::istringstream l(line);
    std::string word;
    l >> word;
    if (word == "tables") {
      std::string k, s;
      l >> id.tables >> k >> id.key >> s >> id.seed;
    } else if (word == "descriptor") {
      id.descriptor = line.size() > 11 ? line.substr(11) : "";
    } else if (word == "sequence") {
      std::uint64_t rows = 0, fp = 0;
      l >> rows >> std::hex >> fp;
      id.sequences.push_back({rows, fp});
    } else if (word == "name") {
      id.name = line.size() > 5 ? line.substr(5) : "";
    }
    if (l.fail()) throw make_error(where, "malformed line '" + line + "'");
  }
  return id;
}

std::string identity_mismatch(const IndexIdentity& held, const IndexIdentity& have) {
  if (held.tables != have.tables || held.key != have.key || held.seed != have.seed)
    return "its tables are tables=" + std::to_string(held.tables) + ",key=" +
           std::to_string(held.key) + ",seed=" + std::to_string(held.seed) + ", this index asks for tables=" +
           std::to_string(have.tables) + ",key=" + std::to_string(have.key) + ",seed=" +
           std::to_string(have.seed);
  if (!have.sequences.empty() && held.descriptor != have.descriptor)
    return "it holds " + held.descriptor + " descriptors, this map " + have.descriptor;
  if (held.sequences.size() < have.sequences.size())
    return "it holds " + std::to_string(held.sequences.size()) + " sequence(s), this map has " +
           std::to_string(have.sequences.size()) + " (publish the map again)";
  for (std::size_t s = 0; s < have.sequences.size(); ++s)
    if (held.sequences[s] != have.sequences[s])
      return "its sequence " + std::to_string(s) + " (" + std::to_string(held.sequences[s].first) +
             " frames) is not this map's (" + std::to_string(have.sequences[s].first) + " frames)";
  return "";
}

std::string bucket_key(const std::string& prefix, std::size_t table, std::uint32_t bucket) {
  char buf[32];
  std::snprintf(buf, sizeof buf, ":%zu:%x", table, bucket);
  return prefix + buf;
}

RedisIndex::RedisIndex(RedisIndexParams params, FloatMetric metric)
    : params_(std::move(params)), metric_(metric), scan_(metric) {
  if (params_.nodes.empty()) throw Error("redis index: no cluster nodes given");
  first_.push_back(0);
}

RedisIndex::~RedisIndex() = default;

std::string RedisIndex::name() const {
  std::string nodes;
  for (const auto& n : params_.nodes) nodes += (nodes.empty() ? "" : "+") + n;
  const LshParams& p = params_.lsh;
  return "redis:nodes=" + nodes + ",prefix=" + params_.prefix + ",tables=" + std::to_string(p.tables) +
         ",key=" + std::to_string(p.key) + ",probe=" + std::to_string(p.probe) +
         ",seed=" + std::to_string(p.seed) + ",scan=" + std::to_string(p.scan);
}

void RedisIndex::add_sequence(const DescriptorMatrix& d) {
  if (!d.is_binary() && !d.is_float32())
    throw Error("redis index: the map stores its floats as " + d.storage_name() +
                "; the Redis index holds binary codes or float32 rows");
  if (sequences_.empty()) {
    keys_ = LshKeys(params_.lsh, d.kind(), d.dims(), "redis index");
    dims_ = d.dims();
    row_bytes_ = d.row_bytes();
  } else if (d.kind() != keys_.kind() || d.dims() != dims_) {
    throw Error("redis index: sequence of " + to_string(d.kind()) + " " + std::to_string(d.dims()) +
                " does not match the index's " + to_string(keys_.kind()) + " " + std::to_string(dims_));
  }
  if (frames_ + d.rows() > 0xFFFFFFFFu) throw Error("redis index: more than 2^32 frames");
  sequences_.push_back(&d);
  frames_ += d.rows();
  first_.push_back(static_cast<std::uint32_t>(frames_));
  scan_.add_sequence(d);
  version_.clear();  // check the cluster against the longer map
}

void RedisIndex::verify(const std::string& version) const {
  const std::string where = "redis index (" + cluster_->describe() + ", prefix '" + params_.prefix + "')";
  if (version.empty())
    throw make_error(where, "the cluster holds no published map (run seqloc map publish MAP --redis ...)");
  const IndexIdentity held = parse_identity(version, where);
  const std::string diff = identity_mismatch(held, make_identity(params_.lsh, sequences_, ""));
  if (!diff.empty())
    throw make_error(where, "the cluster holds another map ('" + held.name + "'): " + diff);
  version_ = version;
}

void RedisIndex::check() const {
  try {
    if (!cluster_) {
      redis::ClusterOptions o;
      o.seeds = params_.nodes;
      o.timeout_ms = params_.timeout_ms;
      o.retry_ms = params_.retry_ms;
      cluster_ = std::make_unique<redis::Cluster>(o);
    }
    const redis::Reply r = cluster_->run({"GET", params_.prefix + ":version"});
    if (r.is_error()) throw Error(cluster_->describe() + ": GET version: " + r.str);
    verify(r.str);
  } catch (const redis::ClusterUnavailable& e) {
    throw IndexUnavailable(std::string("redis index: ") + e.what());
  }
}

redis::ClusterStats RedisIndex::cluster_stats() const {
  return cluster_ ? cluster_->stats() : redis::ClusterStats{};
}

std::vector<std::string> RedisIndex::masters() const {
  return cluster_ ? cluster_->masters() : std::vector<std::string>{};
}

std::vector<Candidate> RedisIndex::fallback(const DescriptorMatrix& query, std::size_t row,
                                            std::size_t k) const {
  last_candidates_ = frames_;
  return scan_.search(query, row, k);
}

std::vector<Candidate> RedisIndex::search(const DescriptorMatrix& query, std::size_t row,
                                          std::size_t k) const {
  if (frames_ == 0 || k == 0) return {};
  if (query.kind() != keys_.kind() || query.dims() != dims_)
    throw Error("redis index: query is " + to_string(query.kind()) + " " +
                std::to_string(query.dims()) + ", the map holds " + to_string(keys_.kind()) + " " +
                std::to_string(dims_));
  if (query.rows() == 0) throw Error("redis index: the query matrix has no rows");
  k = std::min(k, frames_);
  if (frames_ <= params_.lsh.scan) return fallback(query, row, k);
  if (version_.empty()) check();

  // The probed buckets of every table and the version key, one batch.
  batch_.clear();
  for (std::size_t t = 0; t < params_.lsh.tables; ++t) {
    keys_.probes(keys_.key(query, row, t), probes_);
    for (const std::uint32_t p : probes_) batch_.push_back({"GET", bucket_key(params_.prefix, t, p)});
  }
  batch_.push_back({"GET", params_.prefix + ":version"});
  std::vector<redis::Reply> replies;
  try {
    replies = cluster_->run(batch_);
  } catch (const redis::ClusterUnavailable& e) {
    ++unavailable_;
    throw IndexUnavailable(std::string("redis index: ") + e.what());
  }
  const redis::Reply& version = replies.back();
  if (version.is_error()) throw Error(cluster_->describe() + ": GET version: " + version.str);
  if (version.str != version_) verify(version.str);  // republished: still this map?

  const bool binary = keys_.kind() == DescriptorKind::Binary;
  const std::size_t record = 8 + row_bytes_;
  const std::size_t words = binary ? row_bytes_ / 8 : 0;
  code_.resize(words);
  vec_.resize(binary ? 0 : dims_);
  found_.clear();
  found_float_.clear();
  for (std::size_t b = 0; b + 1 < replies.size(); ++b) {
    const redis::Reply& r = replies[b];
    if (r.type == redis::Reply::Type::Nil) continue;
    if (r.type != redis::Reply::Type::String)
      throw Error(cluster_->describe() + ": GET " + batch_[b][1] + ": " +
                  (r.is_error() ? r.str : "not a string"));
    if (r.str.size() % record != 0)
      throw Error(cluster_->describe() + ": bucket " + batch_[b][1] + " holds " +
                  std::to_string(r.str.size()) + " bytes, not whole records of " +
                  std::to_string(record));
    for (std::size_t at = 0; at < r.str.size(); at += record) {
      const char* rec = r.str.data() + at;
      const std::uint32_t seq1 = read_u32(rec), frame = read_u32(rec + 4);
      if (seq1 == 0 || seq1 > sequences_.size()) continue;  // unwritten, or not this map's
      if (frame >= sequences_[seq1 - 1]->rows())
        throw Error(cluster_->describe() + ": bucket " + batch_[b][1] + " has frame " +
                    std::to_string(frame) + " of sequence " + std::to_string(seq1 - 1) +
                    ", which has " + std::to_string(sequences_[seq1 - 1]->rows()) + " frames");
      const std::uint32_t id = first_[seq1 - 1] + frame;
      if (binary) {
        std::memcpy(code_.data(), rec + 8, row_bytes_);
        std::uint32_t d = 0;
        const std::uint64_t* q = query.code(row);
        for (std::size_t w = 0; w < words; ++w)
          d += static_cast<std::uint32_t>(__builtin_popcountll(q[w] ^ code_[w]));
        found_.push_back({d, id});
      } else {
        std::memcpy(vec_.data(), rec + 8, row_bytes_);
        found_float_.push_back({float_distance(query.vec(row), vec_.data(), dims_, metric_), id});
      }
    }
  }
  // A frame found in several tables is one candidate (its distance is the same each time).
  auto ranked = [&](auto& found, auto to_distance) {
    std::sort(found.begin(), found.end());
    found.erase(std::unique(found.begin(), found.end()), found.end());
    last_candidates_ = found.size();
    if (found.size() < k) return fallback(query, row, k);
    std::vector<Candidate> out;
    out.reserve(k);
    for (std::size_t i = 0; i < k; ++i) {
      const std::uint32_t id = found[i].second;
      const auto s = static_cast<std::uint32_t>(
          std::upper_bound(first_.begin(), first_.end(), id) - first_.begin() - 1);
      out.push_back({FrameRef{s, id - first_[s]}, to_distance(found[i].first)});
    }
    return out;
  };
  if (binary) return ranked(found_, [](std::uint32_t d) { return static_cast<float>(d); });
  return ranked(found_float_, [](float d) { return d; });
}

}  // namespace seqloc
