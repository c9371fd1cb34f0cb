#include "runs/online_run.hpp"

#include <algorithm>
#include <array>

#include <boost/accumulators/accumulators.hpp>
#include <boost/accumulators/statistics/extended_p_square.hpp>
#include <boost/accumulators/statistics/stats.hpp>

#include "io/error.hpp"

namespace seqloc {

namespace acc = boost::accumulators;

namespace {
constexpr std::array<double, 3> kProbabilities = {0.5, 0.95, 0.99};
constexpr std::size_t kExact = 1000;  // values kept for exact quantiles of short runs
}  // namespace

struct StreamingQuantiles::Impl {
  acc::accumulator_set<double, acc::stats<acc::tag::extended_p_square>> set{
      acc::tag::extended_p_square::probabilities = kProbabilities};
};

StreamingQuantiles::StreamingQuantiles() : impl_(std::make_unique<Impl>()) {
  first_.reserve(kExact);
}
StreamingQuantiles::~StreamingQuantiles() = default;

void StreamingQuantiles::add(double v) {
  impl_->set(v);
  if (count_ < kExact) first_.push_back(v);
  ++count_;
}

double StreamingQuantiles::quantile(int k) const {
  if (count_ == 0) return 0;
  if (count_ <= kExact) {
    // The nearest rank, as the whole-vector percentile of earlier versions.
    std::vector<double> v = first_;
    const double p = kProbabilities[static_cast<std::size_t>(k)];
    const std::size_t r = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(r), v.end());
    return v[r];
  }
  return acc::extended_p_square(impl_->set)[static_cast<std::size_t>(k)];
}

OnlineRun::OnlineRun(const std::string& out, const std::string& final_path,
                     std::vector<std::string> sequence_names)
    : out_(out, sequence_names), final_(final_path, std::move(sequence_names)) {}

std::size_t OnlineRun::answered(LocalizeResult r, double micros,
                                std::vector<PathEntry>& committed) {
  const std::size_t index = next_++;
  r.query = index;
  out_.write(r);
  ++answered_;
  matched_ += r.matched;
  relocalizations_ += r.relocalized;
  evaluations_ += r.evaluations;
  micros_.add(micros);
  write_final(committed);
  return index;
}

std::size_t OnlineRun::failed() {
  const std::size_t index = next_++;
  out_.write_failed(index);
  ++failed_;
  pending_failures_.emplace_back(answered_, index);
  return index;
}

void OnlineRun::write_final(std::vector<PathEntry>& entries) {
  for (PathEntry& e : entries) {
    // Failures that came before this search query go first, in stream order.
    while (!pending_failures_.empty() && pending_failures_.front().first <= e.query) {
      final_.write_failed(pending_failures_.front().second);
      pending_failures_.pop_front();
      ++final_shift_;
    }
    e.query += final_shift_;
    final_.write(e);
  }
}

void OnlineRun::finish(std::vector<PathEntry>& rest) {
  write_final(rest);
  for (const auto& f : pending_failures_) final_.write_failed(f.second);
  pending_failures_.clear();
  out_.close();
  final_.close();
}

}  // namespace seqloc
