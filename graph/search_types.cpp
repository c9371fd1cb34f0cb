#include "graph/search_types.hpp"

#include <algorithm>
#include <cmath>

#include "features/error.hpp"

namespace seqloc {

void QueryCosts::costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
                       float* out) const {
  for (std::uint32_t k = 0; k < count; ++k) out[k] = cost(sequence, first + k);
}

std::size_t ReferenceLayout::total_frames() const {
  std::size_t n = 0;
  for (std::uint32_t t = 0; t < sequence_count(); ++t) n += sequence_length(t);
  return n;
}

LinkedLayout::LinkedLayout(std::vector<std::uint32_t> lengths,
                           const std::vector<std::pair<FrameRef, FrameRef>>& links)
    : lengths_(std::move(lengths)) {
  std::size_t total = 0;
  for (auto len : lengths_) {
    first_frame_.push_back(total);
    total += len;
  }
  auto global = [&](FrameRef r) {
    if (r.sequence >= lengths_.size() || r.frame >= lengths_[r.sequence])
      throw Error("layout: correspondence to (sequence " + std::to_string(r.sequence) + ", frame " +
                  std::to_string(r.frame) + ") outside the map");
    return first_frame_[r.sequence] + r.frame;
  };
  offsets_.assign(total + 1, 0);
  for (const auto& [a, b] : links) {
    if (a.sequence == b.sequence && a.frame == b.frame) continue;
    offsets_[global(a) + 1]++;
    offsets_[global(b) + 1]++;
  }
  for (std::size_t g = 0; g < total; ++g) offsets_[g + 1] += offsets_[g];
  targets_.resize(offsets_[total]);
  std::vector<std::size_t> fill(offsets_.begin(), offsets_.end() - 1);
  for (const auto& [a, b] : links) {
    if (a.sequence == b.sequence && a.frame == b.frame) continue;
    targets_[fill[global(a)]++] = b;
    targets_[fill[global(b)]++] = a;
  }
  // A deterministic order per frame, duplicates removed.
  std::vector<std::size_t> new_offsets(total + 1, 0);
  std::vector<FrameRef> compact;
  compact.reserve(targets_.size());
  for (std::size_t g = 0; g < total; ++g) {
    auto b = targets_.begin() + static_cast<std::ptrdiff_t>(offsets_[g]);
    auto e = targets_.begin() + static_cast<std::ptrdiff_t>(offsets_[g + 1]);
    std::sort(b, e, [](FrameRef x, FrameRef y) {
      return x.sequence != y.sequence ? x.sequence < y.sequence : x.frame < y.frame;
    });
    e = std::unique(b, e);
    compact.insert(compact.end(), b, e);
    new_offsets[g + 1] = compact.size();
  }
  offsets_.swap(new_offsets);
  targets_.swap(compact);
}

const FrameRef* LinkedLayout::correspondences(std::uint32_t sequence, std::uint32_t frame,
                                              std::size_t* count) const {
  const std::size_t g = first_frame_.at(sequence) + frame;
  *count = offsets_[g + 1] - offsets_[g];
  return *count ? targets_.data() + offsets_[g] : nullptr;
}

std::string to_string(CostNormalisation n) {
  return n == CostNormalisation::None ? "none" : "local_contrast";
}

CostNormalisation parse_cost_normalisation(const std::string& text) {
  if (text == "none") return CostNormalisation::None;
  if (text == "local_contrast") return CostNormalisation::LocalContrast;
  throw Error("unknown cost normalisation '" + text + "' (expected none or local_contrast)");
}

void SearchConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& why) {
    throw Error("search config: " + field + " " + why);
  };
  if (!std::isfinite(non_match_cost)) bad("non_match_cost", "must be a finite number");
  if (step_min > step_max) bad("step_min", "must not exceed step_max");
  if (step_max - step_min > 64) bad("step_max", "fan-out wider than 64 frames is not supported");
  if (!(transition_penalty >= 0) || !std::isfinite(transition_penalty))
    bad("transition_penalty", "must be >= 0");
  if (!(sigma >= 0) || !std::isfinite(sigma)) bad("sigma", "must be >= 0 (0 = estimate)");
  if (normalisation_window < 2) bad("normalisation_window", "must be at least 2");
  if (!(decay > 0 && decay <= 1)) bad("decay", "must be in (0, 1]");
  if (!(expansion_rate > 0 && expansion_rate <= 1)) bad("expansion_rate", "must be in (0, 1]");
  if (max_nodes < 1) bad("max_nodes", "must be at least 1");
  if (hypothesis_radius < 0 || hypothesis_radius > 1000)
    bad("hypothesis_radius", "must be in 0..1000");
  if (!std::isfinite(switch_cost) || switch_cost < 0) bad("switch_cost", "must be >= 0");
  if (lost_window < 1 || lost_window > 32) bad("lost_window", "must be in 1..32");
  if (!(lost_fraction >= 0 && lost_fraction <= 1)) bad("lost_fraction", "must be in [0, 1]");
  if (!std::isfinite(relocalization_cost) || relocalization_cost < 0)
    bad("relocalization_cost", "must be >= 0");
  if (max_lag < 2) bad("max_lag", "must be at least 2");
}

}  // namespace seqloc
