#pragma once
// The source paths of a sequence's frames, stored without a std::string per frame.
//
// A map of a million frames must cost well under 64 bytes per frame beyond its
// descriptors, and a std::string is 32 bytes before its text. Paths of one drive share
// almost everything: "/data/drive3/frame_" + "000123" + ".png". The pool keeps the
// longest common prefix and suffix once and, per frame, only the middle part in one
// character buffer with a 32-bit offset - 4 bytes plus the differing characters (6 in
// the example). Any path is rebuilt in O(length).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace seqloc {

class PathPool {
 public:
  PathPool() = default;
  // Throws seqloc::Error when the differing characters exceed 4 GiB.
  static PathPool build(const std::vector<std::string_view>& paths);
  static PathPool build(const std::vector<std::string>& paths);

  std::size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  bool empty() const { return size() == 0; }
  std::string at(std::size_t i) const;
  const std::string& prefix() const { return prefix_; }
  const std::string& suffix() const { return suffix_; }
  std::string_view middle(std::size_t i) const {
    return std::string_view(chars_).substr(offsets_[i], offsets_[i + 1] - offsets_[i]);
  }
  // Heap bytes held (capacities, so it is what the process really pays).
  std::size_t memory_bytes() const;

  friend bool operator==(const PathPool& a, const PathPool& b) {
    return a.prefix_ == b.prefix_ && a.suffix_ == b.suffix_ && a.chars_ == b.chars_ &&
           a.offsets_ == b.offsets_;
  }
  friend bool operator!=(const PathPool& a, const PathPool& b) { return !(a == b); }

 private:
  std::string prefix_;
  std::string suffix_;
  std::string chars_;
  std::vector<std::uint32_t> offsets_;  // size() + 1 entries
};

}  // namespace seqloc
