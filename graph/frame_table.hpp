#pragma once
// A small open-addressing map from FrameRef to a 32-bit value, cleared in O(1) between
// query rows by a generation stamp. The search inserts a few dozen frames per row and
// clears the table every row; std::unordered_map allocates a node per insert and frees
// them all on clear(), which costs more than the whole rest of a row's work at this size.
#include <cstdint>
#include <vector>

#include "graph/search_types.hpp"

namespace seqloc::detail {

class FrameTable {
 public:
  static constexpr std::uint32_t kMissing = 0xffffffffu;

  explicit FrameTable(std::size_t initial_capacity = 256) { resize(initial_capacity); }

  void clear() {
    ++generation_;
    size_ = 0;
    if (generation_ == 0) {  // wrapped: really clear once every 2^32 rows
      for (auto& s : slots_) s.generation = 0;
      generation_ = 1;
    }
  }

  std::size_t size() const { return size_; }

  // The value stored for `key` (with a 16-bit tag, e.g. a speed state), or kMissing.
  // Keys pack (tag, sequence, frame) into 64 bits: sequences must be below 65536.
  std::uint32_t find(FrameRef key, std::uint16_t tag = 0) const {
    const std::uint64_t k = pack(key, tag);
    for (std::size_t i = hash(k) & mask_;; i = (i + 1) & mask_) {
      const Slot& s = slots_[i];
      if (s.generation != generation_) return kMissing;
      if (s.key == k) return s.value;
    }
  }

  // Inserts key -> value unless present; returns the stored value either way, and
  // whether it inserted.
  std::uint32_t insert(FrameRef key, std::uint32_t value, bool* inserted,
                       std::uint16_t tag = 0) {
    return insert_packed(pack(key, tag), value, inserted);
  }

 private:
  struct Slot {
    std::uint64_t key = 0;
    std::uint32_t value = 0;
    std::uint32_t generation = 0;
  };

  std::uint32_t insert_packed(std::uint64_t k, std::uint32_t value, bool* inserted) {
    if ((size_ + 1) * 2 > slots_.size()) grow();
    for (std::size_t i = hash(k) & mask_;; i = (i + 1) & mask_) {
      Slot& s = slots_[i];
      if (s.generation != generation_) {
        s = {k, value, generation_};
        ++size_;
        *inserted = true;
        return value;
      }
      if (s.key == k) {
        *inserted = false;
        return s.value;
      }
    }
  }

  static std::uint64_t pack(FrameRef r, std::uint16_t tag) {
    return (static_cast<std::uint64_t>(tag) << 48) |
           (static_cast<std::uint64_t>(r.sequence & 0xffffu) << 32) | r.frame;
  }
  static std::size_t hash(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdull;
    k ^= k >> 33;
    return static_cast<std::size_t>(k);
  }
  void resize(std::size_t capacity) {
    std::size_t n = 16;
    while (n < capacity) n *= 2;
    slots_.assign(n, Slot{});
    mask_ = n - 1;
    generation_ = 1;
    size_ = 0;
  }
  void grow() {
    std::vector<Slot> old;
    old.swap(slots_);
    const std::uint32_t gen = generation_;
    resize(old.size() * 2);
    for (const Slot& s : old) {
      if (s.generation != gen) continue;
      bool inserted = false;
      insert_packed(s.key, s.value, &inserted);
    }
  }

  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
  std::uint32_t generation_ = 1;
  std::size_t size_ = 0;
};

}  // namespace seqloc::detail
