#pragma once
// Which frames of other sequences show the same place (paper 001's M(j, t)), for maps/ and
// graph/ alike: one CSR table over frame ids numbered across the sequences (the frames of
// sequence 0, then of sequence 1, ...). A Map owns one; the search reads the map's own
// (engine's MapLayout) and a cost matrix or a test builds one (graph's LinkedLayout), so
// correspondences exist in one representation and are never copied into another.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "features/frame_ref.hpp"

namespace seqloc {

// A frame's number across all sequences.
using FrameId = std::uint32_t;

// A read-only view of contiguous values (C++17 has no std::span).
template <typename T>
class Span {
 public:
  Span() = default;
  Span(const T* data, std::size_t size) : data_(data), size_(size) {}
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }
  const T* data() const { return data_; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  const T& operator[](std::size_t i) const { return data_[i]; }

 private:
  const T* data_ = nullptr;
  std::size_t size_ = 0;
};

class FrameLinks {
 public:
  static constexpr std::size_t kMaxSequences = 65535;

  FrameLinks() = default;
  // Sequences of these lengths without links.
  explicit FrameLinks(const std::vector<std::uint32_t>& lengths);

  // Appends a sequence of `length` frames without links. Throws seqloc::Error past
  // kMaxSequences sequences or 2^32 - 2 frames (`where` names the sequence).
  void add_sequence(std::size_t length, const char* where = "sequence");
  // Replaces the links by `pairs`: each key is (a << 32 | b) for ids a < b (a map allows only
  // pairs of different sequences; Map checks that); order and duplicates do not matter. Every row then
  // lists its partners ascending. Throws for more than 2^31 pairs.
  void set_links(std::vector<std::uint64_t> pairs);
  // The current links as such keys, ascending.
  std::vector<std::uint64_t> link_keys() const;

  std::size_t sequence_count() const { return first_.size() - 1; }
  std::uint32_t sequence_length(std::size_t t) const { return first_[t + 1] - first_[t]; }
  std::size_t frame_count() const { return first_.back(); }
  FrameId first_id(std::size_t t) const { return first_[t]; }
  FrameId id(std::size_t t, std::size_t j) const { return first_[t] + static_cast<FrameId>(j); }
  FrameId id(FrameRef r) const { return id(r.sequence, r.frame); }
  FrameRef ref(FrameId id) const {
    const std::uint32_t t = sequence_of_[id];
    return {t, id - first_[t]};
  }
  // The frames linked to `id`, ascending. O(1).
  Span<FrameId> corresponding(FrameId id) const {
    return {targets_.data() + offsets_[id], offsets_[id + 1] - offsets_[id]};
  }
  std::size_t pair_count() const { return targets_.size() / 2; }
  std::size_t memory_bytes() const;

 private:
  std::vector<FrameId> first_{0};           // sequence_count() + 1
  std::vector<std::uint16_t> sequence_of_;  // per frame id
  std::vector<std::uint32_t> offsets_{0};   // frame_count() + 1
  std::vector<FrameId> targets_;            // both directions of every pair
};

}  // namespace seqloc
