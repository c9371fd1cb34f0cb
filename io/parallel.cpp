#include "io/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

namespace seqloc {

void parallel_for_index(std::size_t n, const std::function<void(std::size_t)>& fn,
                        const ParallelOptions& options) {
  if (n == 0) {
    if (options.progress) options.progress(0, 0);
    return;
  }
  const unsigned pool = static_cast<unsigned>(std::max(1, cv::getNumThreads()));
  const unsigned threads = options.threads == 0 ? pool : std::min(options.threads, pool);
  const std::size_t chunk = options.chunk == 0 ? n : options.chunk;
  std::exception_ptr first_error;
  std::size_t first_failed = n;
  std::vector<std::exception_ptr> errors;
  for (std::size_t begin = 0; begin < n; begin += chunk) {
    const std::size_t end = std::min(n, begin + chunk);
    errors.assign(end - begin, nullptr);
    auto run = [&](std::size_t i) {
      try {
        fn(i);
      } catch (...) {
        errors[i - begin] = std::current_exception();
      }
    };
    const std::size_t workers = std::min<std::size_t>(threads, end - begin);
    if (workers <= 1) {
      for (std::size_t i = begin; i < end; ++i) run(i);
    } else {
      // One stripe per worker, each taking the next index until none is left: at most
      // `workers` tasks at once, and a slow task does not hold up a fixed share of the rest.
      std::atomic<std::size_t> next{begin};
      cv::parallel_for_(
          cv::Range(0, static_cast<int>(workers)),
          [&](const cv::Range& stripes) {
            for (int s = stripes.start; s < stripes.end; ++s)
              for (std::size_t i = next++; i < end; i = next++) run(i);
          },
          static_cast<double>(workers));
    }
    for (std::size_t k = 0; k < errors.size() && first_failed == n; ++k)
      if (errors[k]) first_failed = begin + k, first_error = errors[k];
    if (options.progress) options.progress(end, n);
  }
  if (first_error) std::rethrow_exception(first_error);
}

}  // namespace seqloc
