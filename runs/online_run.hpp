#pragma once
// The bookkeeping of one online run (`seqloc localize`) in memory that does not grow with
// the stream: every answer goes to the results CSV as it comes, final-path entries go to the
// final CSV as the search commits them (a kill loses only the uncommitted tail), times go
// into a streaming quantile estimate, counts are counts. A frame that could not be read or
// described is a hidden row with empty cost, lost, relocalized, evaluations and confidence
// (in both files), counted in the summary; the search never sees it, so stream indices and
// search queries differ by the failures so far, which this class maps back.
#include <cstddef>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "engine/localizer.hpp"
#include "runs/results.hpp"

namespace seqloc {

// Streaming estimates of the median, p95 and p99 (P-square, Boost.Accumulators): constant
// memory; exact for the first few values, within a few percent after.
class StreamingQuantiles {
 public:
  StreamingQuantiles();
  ~StreamingQuantiles();
  StreamingQuantiles(const StreamingQuantiles&) = delete;
  StreamingQuantiles& operator=(const StreamingQuantiles&) = delete;
  void add(double v);
  std::size_t count() const { return count_; }
  double median() const { return quantile(0); }
  double p95() const { return quantile(1); }
  double p99() const { return quantile(2); }

 private:
  double quantile(int k) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t count_ = 0;
  std::vector<double> first_;  // the first few values, for exact quantiles of short runs
};

class OnlineRun {
 public:
  // `out` and `final_path` as ResultsWriter takes them; they must differ.
  OnlineRun(const std::string& out, const std::string& final_path,
            std::vector<std::string> sequence_names);

  // The search's answer to the next frame of the stream, its time, and the final-path
  // entries the search committed with it (their queries turned into stream indices, in
  // place). Returns the frame's stream index.
  std::size_t answered(LocalizeResult r, double micros, std::vector<PathEntry>& committed);
  // The next frame of the stream could not be answered. Returns its stream index.
  std::size_t failed();
  // End of the stream: the rest of the final path (turned into stream indices); closes both
  // files.
  void finish(std::vector<PathEntry>& rest);

  std::size_t frames() const { return next_; }  // answered + failed
  std::size_t failures() const { return failed_; }
  std::size_t matched() const { return matched_; }
  std::size_t relocalizations() const { return relocalizations_; }
  std::size_t evaluations() const { return evaluations_; }
  const StreamingQuantiles& micros() const { return micros_; }

 private:
  void write_final(std::vector<PathEntry>& entries);

  ResultsWriter out_, final_;
  std::size_t next_ = 0, answered_ = 0, failed_ = 0;
  std::size_t matched_ = 0, relocalizations_ = 0, evaluations_ = 0;
  StreamingQuantiles micros_;
  // Failures the final file has not passed yet: (answered search queries before it, its
  // stream index). Bounded by the failures within the search's uncommitted lag.
  std::deque<std::pair<std::size_t, std::size_t>> pending_failures_;
  std::size_t final_shift_ = 0;  // failures written to the final file so far
};

}  // namespace seqloc
