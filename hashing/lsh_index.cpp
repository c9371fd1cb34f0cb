#include "hashing/lsh_index.hpp"

#include <algorithm>
#include <numeric>
#include <random>

#include "features/target_clones.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

// Hamming distance of short codes, inlined in the probe loop: the dispatching kernel of
// features/ costs a call per frame, which at a few hundred to a few thousand frames per
// query is most of the time. Compiled with and without POPCNT (function multi-versioning).
SEQLOC_TARGET_CLONES("popcnt", "default") void rerank(
    const std::uint64_t* query, std::size_t words, const std::uint64_t* const* codes,
    const std::uint32_t* ids, std::size_t n,
    std::vector<std::pair<std::uint32_t, std::uint32_t>>& out) {
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t d = 0;
    for (std::size_t w = 0; w < words; ++w)
      d += static_cast<std::uint32_t>(__builtin_popcountll(query[w] ^ codes[i][w]));
    out.push_back({d, ids[i]});
  }
}

}  // namespace

LshIndex::LshIndex(LshParams params, FloatMetric metric)
    : params_(params), metric_(metric), scan_(metric) {
  if (params_.tables == 0 || params_.key == 0 || params_.key > 24 || params_.probe > 2)
    throw Error("lsh index: tables must be >= 1, key in [1, 24], probe 0, 1 or 2");
  first_.push_back(0);
}

std::string LshIndex::name() const {
  return "lsh:tables=" + std::to_string(params_.tables) + ",key=" + std::to_string(params_.key) +
         ",probe=" + std::to_string(params_.probe) + ",seed=" + std::to_string(params_.seed) +
         ",scan=" + std::to_string(params_.scan);
}

void LshIndex::add_sequence(const DescriptorMatrix& d) {
  if (sequences_.empty()) {
    keys_ = LshKeys(params_, d.kind(), d.dims(), "lsh index");
    bits_ = d.dims();
    words_ = d.words_per_row();
  } else if (d.kind() != keys_.kind() || d.dims() != bits_) {
    throw Error("lsh index: sequence of " + to_string(d.kind()) + " " + std::to_string(d.dims()) +
                " does not match the index's " + to_string(keys_.kind()) + " " +
                std::to_string(bits_));
  }
  if (frames_ + d.rows() > 0xFFFFFFFFu) throw Error("lsh index: more than 2^32 frames");
  sequences_.push_back(&d);
  frames_ += d.rows();
  first_.push_back(static_cast<std::uint32_t>(frames_));
  scan_.add_sequence(d);
  built_ = false;
}

void LshIndex::build() const {
  // Up to `scan` frames the search scans them and never reads the tables: none are built.
  if (built_ || frames_ <= params_.scan) return;
  const std::size_t buckets = std::size_t{1} << params_.key;
  offsets_.assign(params_.tables, {});
  ids_.assign(params_.tables, {});
  std::vector<std::uint32_t> keys(frames_);
  for (std::size_t t = 0; t < params_.tables; ++t) {
    // Counting sort of the frames by key: ids within a bucket stay in (sequence, frame)
    // order, so the tables do not depend on anything but the codes and the seed.
    std::vector<std::uint32_t>& off = offsets_[t];
    off.assign(buckets + 1, 0);
    std::size_t id = 0;
    for (const DescriptorMatrix* s : sequences_)
      for (std::size_t j = 0; j < s->rows(); ++j, ++id) {
        keys[id] = keys_.key(*s, j, t);
        ++off[keys[id] + 1];
      }
    std::partial_sum(off.begin(), off.end(), off.begin());
    std::vector<std::uint32_t> next(off.begin(), off.end() - 1);
    ids_[t].resize(frames_);
    for (std::size_t i = 0; i < frames_; ++i)
      ids_[t][next[keys[i]]++] = static_cast<std::uint32_t>(i);
  }
  seen_.assign(frames_, 0);
  stamp_ = 0;
  built_ = true;
}

std::size_t LshIndex::memory_bytes() const {
  std::size_t bytes = seen_.capacity() * sizeof(std::uint32_t);
  for (const auto& o : offsets_) bytes += o.capacity() * sizeof(std::uint32_t);
  for (const auto& i : ids_) bytes += i.capacity() * sizeof(std::uint32_t);
  return bytes + keys_.memory_bytes();
}

FrameRef LshIndex::frame_of(std::uint32_t id) const {
  const auto t = static_cast<std::uint32_t>(std::upper_bound(first_.begin(), first_.end(), id) -
                                            first_.begin() - 1);
  return FrameRef{t, id - first_[t]};
}

void LshIndex::check_query(const DescriptorMatrix& query) const {
  if (query.kind() != keys_.kind() || query.dims() != bits_)
    throw Error("lsh index: query is " + to_string(query.kind()) + " " +
                std::to_string(query.dims()) + ", the map holds " + to_string(keys_.kind()) + " " +
                std::to_string(bits_));
  if (query.rows() == 0) throw Error("lsh index: the query matrix has no rows");
}

std::vector<Candidate> LshIndex::search(const DescriptorMatrix& query, std::size_t row,
                                        std::size_t k) const {
  if (frames_ == 0 || k == 0) return {};
  check_query(query);
  k = std::min(k, frames_);
  if (frames_ <= params_.scan) {
    last_candidates_ = frames_;
    return scan_.search(query, row, k);
  }
  build();
  if (++stamp_ == 0) {  // the stamp wrapped: forget every old mark
    std::fill(seen_.begin(), seen_.end(), 0);
    stamp_ = 1;
  }
  found_.clear();
  found_float_.clear();
  const bool binary = keys_.kind() == DescriptorKind::Binary;
  std::vector<const std::uint64_t*> codes;
  std::vector<std::uint32_t> fresh;
  std::vector<float> qbuf;
  const float* qrow = nullptr;
  for (std::size_t t = 0; t < params_.tables; ++t) {
    keys_.probes(keys_.key(query, row, t), probes_);
    for (const std::uint32_t p : probes_) {
      const std::uint32_t* ids = ids_[t].data();
      codes.clear();
      fresh.clear();
      for (std::uint32_t i = offsets_[t][p]; i < offsets_[t][p + 1]; ++i) {
        const std::uint32_t id = ids[i];
        if (seen_[id] == stamp_) continue;
        seen_[id] = stamp_;
        const FrameRef f = frame_of(id);
        if (binary) {
          codes.push_back(sequences_[f.sequence]->code(f.frame));
          fresh.push_back(id);
        } else {
          if (qrow == nullptr) qrow = float_row(query, row, qbuf);
          found_float_.push_back({float_distance(qrow, *sequences_[f.sequence], f.frame, metric_), id});
        }
      }
      if (binary) rerank(query.code(row), words_, codes.data(), fresh.data(), fresh.size(), found_);
    }
  }
  if (!binary) {
    last_candidates_ = found_float_.size();
    if (found_float_.size() < k) {
      last_candidates_ = frames_;
      return scan_.search(query, row, k);
    }
    std::partial_sort(found_float_.begin(), found_float_.begin() + static_cast<std::ptrdiff_t>(k),
                      found_float_.end());
    std::vector<Candidate> out;
    out.reserve(k);
    for (std::size_t i = 0; i < k; ++i)
      out.push_back({frame_of(found_float_[i].second), found_float_[i].first});
    return out;
  }
  last_candidates_ = found_.size();
  if (found_.size() < k) {
    last_candidates_ = frames_;
    return scan_.search(query, row, k);
  }
  // Global ids grow with (sequence, frame), so (distance, id) is the interface's order.
  std::partial_sort(found_.begin(), found_.begin() + static_cast<std::ptrdiff_t>(k), found_.end());
  std::vector<Candidate> out;
  out.reserve(k);
  for (std::size_t i = 0; i < k; ++i)
    out.push_back({frame_of(found_[i].second), static_cast<float>(found_[i].first)});
  return out;
}

}  // namespace seqloc
