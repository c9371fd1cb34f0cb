#include <algorithm>
#include <limits>
#include <optional>

#include "features/pq.hpp"
#include "features/target_clones.hpp"
#include "hashing/candidate_index.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

// Every (distance, id) at or under the k-th smallest of d[0 .. n), in no order. Keeps the
// frames at or under the current k-th best distance; a block of 64 whose minimum is over it
// (nearly every block once it has settled) costs one vectorised min. Compiled for AVX-512,
// AVX2 and the baseline (function multi-versioning): the baseline has no unsigned 32-bit
// min instruction and runs this about 2x slower.
SEQLOC_TARGET_CLONES("avx512f", "avx2", "default") void select_nearest(
    const std::uint32_t* d, std::size_t n, std::size_t k,
    std::vector<std::pair<std::uint32_t, std::uint32_t>>& kept) {
  std::uint32_t cut = std::numeric_limits<std::uint32_t>::max();
  kept.clear();
  constexpr std::size_t kBlock = 64;
  for (std::size_t b0 = 0; b0 < n; b0 += kBlock) {
    const std::size_t b1 = std::min(n, b0 + kBlock);
    std::uint32_t lo = d[b0];
    for (std::size_t j = b0 + 1; j < b1; ++j) lo = std::min(lo, d[j]);
    if (lo > cut) continue;
    for (std::size_t j = b0; j < b1; ++j) {
      if (d[j] > cut) continue;
      kept.push_back({d[j], static_cast<std::uint32_t>(j)});
      if (kept.size() >= 4 * k + kBlock) {
        std::nth_element(kept.begin(), kept.begin() + static_cast<std::ptrdiff_t>(k - 1),
                         kept.end());
        cut = kept[k - 1].first;
        kept.erase(std::remove_if(kept.begin(), kept.end(),
                                  [&](const auto& e) { return e.first > cut; }),
                   kept.end());
      }
    }
  }
}

}  // namespace

void ExactScanIndex::add_sequence(const DescriptorMatrix& d) {
  if (!sequences_.empty() &&
      (d.kind() != sequences_[0]->kind() || d.dims() != sequences_[0]->dims()))
    throw Error("candidate index: sequence of " + to_string(d.kind()) + " " +
                std::to_string(d.dims()) + " does not match the index's " +
                to_string(sequences_[0]->kind()) + " " + std::to_string(sequences_[0]->dims()));
  sequences_.push_back(&d);
  frames_ += d.rows();
}

std::vector<Candidate> ExactScanIndex::search(const DescriptorMatrix& query, std::size_t row,
                                              std::size_t k) const {
  if (sequences_.empty() || frames_ == 0 || k == 0) return {};
  const DescriptorMatrix& first = *sequences_[0];
  if (query.kind() != first.kind() || query.dims() != first.dims())
    throw Error("candidate index: query is " + to_string(query.kind()) + " " +
                std::to_string(query.dims()) + ", the map holds " + to_string(first.kind()) + " " +
                std::to_string(first.dims()));
  k = std::min(k, frames_);
  // Keep a pool of the best 2k seen so far and trim it when full: one pass over the
  // distances, O(n) with a small constant, instead of sorting the whole map.
  pool_.clear();
  float worst = std::numeric_limits<float>::infinity();
  auto better = [](const Candidate& a, const Candidate& b) {
    if (a.distance != b.distance) return a.distance < b.distance;
    return a.frame < b.frame;
  };
  auto offer = [&](std::uint32_t t, std::size_t j, float dist) {
    if (pool_.size() >= k && dist > worst) return;
    pool_.push_back({FrameRef{t, static_cast<std::uint32_t>(j)}, dist});
    if (pool_.size() >= 2 * k) {
      std::nth_element(pool_.begin(), pool_.begin() + static_cast<std::ptrdiff_t>(k - 1),
                       pool_.end(), better);
      pool_.resize(k);
      worst = pool_[k - 1].distance;
      for (const Candidate& c : pool_) worst = std::max(worst, c.distance);
    }
  };
  if (first.is_binary()) {
    // One pass of the distance kernel, then select_nearest() over the distances.
    hamming_.resize(frames_);
    std::size_t at = 0;
    for (std::uint32_t t = 0; t < sequences_.size(); ++t) {
      const DescriptorMatrix* s = sequences_[t];
      if (!s->empty()) hamming_one_to_many(query.code(row), *s, hamming_.data() + at);
      at += s->rows();
    }
    select_nearest(hamming_.data(), frames_, k, kept_);
    // Map-wide ids back to (sequence, frame).
    std::vector<std::size_t> first(sequences_.size() + 1, 0);
    for (std::size_t t = 0; t < sequences_.size(); ++t) first[t + 1] = first[t] + sequences_[t]->rows();
    for (const auto& [dist, id] : kept_) {
      const auto t = static_cast<std::uint32_t>(
          std::upper_bound(first.begin(), first.end(), static_cast<std::size_t>(id)) - first.begin() - 1);
      pool_.push_back({FrameRef{t, static_cast<std::uint32_t>(id - first[t])}, static_cast<float>(dist)});
    }
  } else {
    std::vector<float> qbuf;
    const float* q = float_row(query, row, qbuf);
    // PQ codes: one table of the query's distances for every sequence of the codebook
    // (float_one_to_many would build it again for each sequence).
    std::optional<PqDistanceTable> table;
    const PqCodebook* table_of = nullptr;
    for (std::uint32_t t = 0; t < sequences_.size(); ++t) {
      const DescriptorMatrix& s = *sequences_[t];
      if (s.empty()) continue;
      floats_.resize(s.rows());
      if (s.is_pq()) {
        if (table_of != s.pq_codebook().get()) {
          table.emplace(*s.pq_codebook(), q, metric_);
          table_of = s.pq_codebook().get();
        }
        table->distances(s.pq_code(0), s.rows(), floats_.data());
      } else {
        float_one_to_many(q, s, floats_.data(), metric_);
      }
      for (std::size_t j = 0; j < s.rows(); ++j) offer(t, j, floats_[j]);
    }
  }
  std::sort(pool_.begin(), pool_.end(), better);
  if (pool_.size() > k) pool_.resize(k);
  return pool_;
}

}  // namespace seqloc
