#include "graph/search_types.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "io/error.hpp"

namespace seqloc {

void QueryCosts::costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
                       float* out) const {
  for (std::uint32_t k = 0; k < count; ++k) out[k] = cost(sequence, first + k);
}

LinkedLayout::LinkedLayout(const std::vector<std::uint32_t>& lengths,
                           const std::vector<std::pair<FrameRef, FrameRef>>& links)
    : ReferenceLayout(own_), own_(lengths) {
  auto id = [&](FrameRef r) {
    if (r.sequence >= lengths.size() || r.frame >= lengths[r.sequence])
      throw Error("layout: correspondence to (sequence " + std::to_string(r.sequence) + ", frame " +
                  std::to_string(r.frame) + ") outside the map");
    return own_.id(r);
  };
  std::vector<std::uint64_t> keys;
  keys.reserve(links.size());
  for (const auto& [a, b] : links) {
    FrameId x = id(a), y = id(b);
    if (x == y) continue;
    if (x > y) std::swap(x, y);
    keys.push_back((std::uint64_t{x} << 32) | y);
  }
  own_.set_links(std::move(keys));
}

std::string to_string(CostNormalisation n) {
  return n == CostNormalisation::None ? "none" : "local_contrast";
}

CostNormalisation parse_cost_normalisation(const std::string& text) {
  if (text == "none") return CostNormalisation::None;
  if (text == "local_contrast") return CostNormalisation::LocalContrast;
  throw Error("unknown cost normalisation '" + text + "' (expected none or local_contrast)");
}

std::string to_string(Speed s) {
  return s.den == 1 ? std::to_string(s.num) : std::to_string(s.num) + "/" + std::to_string(s.den);
}

Speed parse_speed(const std::string& text) {
  auto bad = [&] {
    return Error("speed '" + text +
                 "': expected a/b (e.g. 1/4, 3/2), a whole number, or a decimal such as 0.5");
  };
  Speed s;
  try {
    std::size_t used = 0;
    const auto slash = text.find('/');
    if (slash != std::string::npos) {
      s.num = std::stoi(text.substr(0, slash), &used);
      if (used != slash) throw bad();
      const std::string d = text.substr(slash + 1);
      s.den = std::stoi(d, &used);
      if (used != d.size()) throw bad();
    } else {
      const double x = std::stod(text, &used);
      if (used != text.size() || !std::isfinite(x)) throw bad();
      s.den = 0;
      for (int b = 1; b <= 12 && s.den == 0; ++b)
        if (std::abs(x * b - std::round(x * b)) < 1e-6) {
          s.den = b;
          s.num = static_cast<int>(std::lround(x * b));
        }
      if (s.den == 0) throw bad();
    }
  } catch (const std::logic_error&) {
    throw bad();
  }
  if (s.num < 1 || s.den < 1 || s.den > 12 || s.num > 64)
    throw Error("speed '" + text + "': must be a/b with 1 <= a <= 64 and 1 <= b <= 12");
  const int g = std::gcd(s.num, s.den);
  s.num /= g;
  s.den /= g;
  return s;
}

std::vector<Speed> default_speeds() {
  return {{1, 4}, {1, 3}, {1, 2}, {2, 3}, {1, 1}, {3, 2}, {2, 1}, {3, 1}, {4, 1}};
}

SearchConfig default_search_config() {
  SearchConfig c;
  c.speeds = {{1, 4}, {1, 3}, {1, 2}, {2, 3}, {4, 5}, {1, 1}, {5, 4}, {3, 2}, {2, 1}, {3, 1}, {4, 1}};
  c.transition_penalty = 12.0f;
  c.normalisation_window = 16;
  c.contrast_floor = 1.0f;
  c.standout_entry = true;
  c.background_frames = 64;
  c.margin_window = 100;
  c.off_map_margin = 5.0f;
  c.max_nodes = 256;
  c.relocalization_trace = 32;
  return c;
}

void SearchConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& why) {
    throw Error("search config: " + field + " " + why);
  };
  if (!std::isfinite(non_match_cost)) bad("non_match_cost", "must be a finite number");
  if (step_min > step_max) bad("step_min", "must not exceed step_max");
  if (step_max - step_min > 64) bad("step_max", "fan-out wider than 64 frames is not supported");
  if (speeds.empty()) bad("speeds", "must list at least one speed");
  bool one = false;
  std::size_t states = 0;
  for (std::size_t k = 0; k < speeds.size(); ++k) {
    if (speeds[k].num < 1 || speeds[k].den < 1 || speeds[k].den > 12 || speeds[k].num > 64)
      bad("speeds", "entry " + to_string(speeds[k]) + " must be a/b with 1 <= a <= 64, 1 <= b <= 12");
    if (k > 0 && !(speeds[k - 1].value() < speeds[k].value()))
      bad("speeds", "must be strictly ascending");
    one = one || (speeds[k].num == 1 && speeds[k].den == 1);
    states += static_cast<std::size_t>(speeds[k].den);
  }
  if (!one) bad("speeds", "must contain 1 (relocalized paths start at speed 1)");
  if (states > 128) bad("speeds", "too many speed states (the denominators sum to more than 128)");
  if (!(speed_change_cost >= 0) || !std::isfinite(speed_change_cost))
    bad("speed_change_cost", "must be >= 0");
  if (!(speed_entry_cost >= 0) || !std::isfinite(speed_entry_cost))
    bad("speed_entry_cost", "must be >= 0");
  if (!(contrast_floor >= 0) || !std::isfinite(contrast_floor))
    bad("contrast_floor", "must be >= 0");
  if (background_frames > 100000) bad("background_frames", "must be at most 100000");
  if (distinct_radius < 0 || distinct_radius > 100000)
    bad("distinct_radius", "must be in 0..100000");
  if (margin_window < 1 || margin_window > 10000) bad("margin_window", "must be in 1..10000");
  if (!(off_map_margin >= 0) || !std::isfinite(off_map_margin))
    bad("off_map_margin", "must be >= 0 (0 = never off the map)");
  if (!std::isfinite(confidence_center)) bad("confidence_center", "must be a finite number");
  if (!(confidence_slope > 0) || !std::isfinite(confidence_slope))
    bad("confidence_slope", "must be > 0");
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
  if (!(relocalization_confidence >= 0 && relocalization_confidence <= 1))
    bad("relocalization_confidence", "must be in [0, 1]");
  // The off-map decision compares the best path with established paths elsewhere, which
  // the periodic candidates seed; the gate withholds them while the search is sure, and
  // asks again when the best path's raw costs sink into the background, which needs a
  // background sample (docs/graph-search.md). Refused rather than silently never saying
  // "no match".
  if (relocalization_confidence > 0 && off_map_margin > 0 && background_frames == 0)
    bad("relocalization_confidence",
        "must be 0 when off_map_margin is above 0 and background_frames is 0: the off-map "
        "decision with the gate needs the background sample to know when to ask");
  if (max_lag < 2) bad("max_lag", "must be at least 2");
  if (relocalization_trace > kMaxRelocalizationTrace)
    bad("relocalization_trace", "must be at most " + std::to_string(kMaxRelocalizationTrace));
}

}  // namespace seqloc
