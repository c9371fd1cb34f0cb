#pragma once
// A frame of a multi-sequence map: sequence t, frame (row) j within it, both 0-based.
// The one type maps, graph, hashing and engine all name frames with.
#include <cstdint>

namespace seqloc {

struct FrameRef {
  std::uint32_t sequence = 0;
  std::uint32_t frame = 0;
  friend bool operator==(FrameRef a, FrameRef b) {
    return a.sequence == b.sequence && a.frame == b.frame;
  }
  friend bool operator!=(FrameRef a, FrameRef b) { return !(a == b); }
  friend bool operator<(FrameRef a, FrameRef b) {
    return a.sequence != b.sequence ? a.sequence < b.sequence : a.frame < b.frame;
  }
};

}  // namespace seqloc
