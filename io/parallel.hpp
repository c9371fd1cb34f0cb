#pragma once
// The one parallel loop of the libraries (map load/save, FAB-MAP training, the synthetic
// world): on OpenCV's thread pool (cv::parallel_for_; TBB in Debian's OpenCV), which the
// describer and the map builder use directly, so that one pool serves the process.
#include <cstddef>
#include <functional>

namespace seqloc {

struct ParallelOptions {
  // At most this many tasks at once; 0 = every thread of OpenCV's pool (all cores);
  // 1 = in order on the calling thread.
  unsigned threads = 0;
  // Called on the calling thread with (tasks done, n) after every `chunk` tasks and at the
  // end; tasks run in chunks then (0 = one chunk of n tasks).
  std::function<void(std::size_t, std::size_t)> progress;
  std::size_t chunk = 0;
};

// fn(i) for every i in [0, n), each exactly once, shared out dynamically. Every task runs
// even when others fail; then the error of the lowest failing index is rethrown, so what a
// caller sees does not depend on the scheduling.
void parallel_for_index(std::size_t n, const std::function<void(std::size_t)>& fn,
                        const ParallelOptions& options = {});

}  // namespace seqloc
