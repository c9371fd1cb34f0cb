#pragma once
// What the lazy and the exact search share beyond the node costs: the speed states of a
// path, and the background sample (the query's costs elsewhere in the map). Both searches
// use these same objects so that they compute bit-identical transitions and margins.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "graph/search_types.hpp"

namespace seqloc {

// The states (speed a/b, phase r) of SearchConfig::speeds, numbered 0..size()-1 in list
// order. From a state a path moves to the same speed, or to the next slower or faster one
// (keeping its place within the period as far as the new denominator allows), and the new
// state says which step in frames is expected for that move.
class SpeedStates {
 public:
  struct Move {
    std::uint16_t state = 0;  // the state after the move
    int step = 1;             // expected step in frames
    bool changed = false;     // a change of speed (charged speed_change_cost)
  };

  explicit SpeedStates(const std::vector<Speed>& speeds);
  std::size_t size() const { return speed_of_.size(); }
  // Speed 1, phase 0.
  std::uint16_t start() const { return start_; }
  // Phase 0 of every speed: where paths from relocalization candidates or the source start
  // (a relocalized query may run at any speed).
  const std::vector<std::uint16_t>& entries() const { return entries_; }
  // Phase 0 of speed `v` (one of the list).
  std::uint16_t entry_of(Speed v) const {
    for (std::size_t k = 0; k < speeds_.size(); ++k)
      if (speeds_[k].num == v.num && speeds_[k].den == v.den) return entries_[k];
    return start_;
  }
  Speed speed(std::uint16_t state) const { return speeds_[speed_of_[state]]; }
  // Speed changes between speed 1 and the state's speed (its distance in the list): a path
  // that enters at another speed pays for them as if it had entered at 1 and changed, so
  // speed 1 is the prior and another speed must be earned by the costs.
  std::size_t changes_from_one(std::uint16_t state) const {
    const std::size_t v = speed_of_[state], one = speed_of_[start_];
    return v > one ? v - one : one - v;
  }
  std::size_t speed_index(std::uint16_t state) const { return speed_of_[state]; }
  // The moves from `state` (1 to 3 of them), in the order slower, same, faster.
  const Move* moves(std::uint16_t state, std::size_t* count) const {
    *count = move_count_[state];
    return moves_.data() + 3 * static_cast<std::size_t>(state);
  }

 private:
  std::vector<Speed> speeds_;
  std::vector<std::uint16_t> speed_of_, phase_of_;
  std::vector<Move> moves_;  // 3 per state
  std::vector<std::uint8_t> move_count_;
  std::vector<std::uint16_t> entries_;
  std::uint16_t start_ = 0;
};

// The query's costs against a fixed sample of map frames spread evenly over the map (every
// frame when the map is smaller): their mean and spread are the background that a match
// must stand out from. A sample frame the query matches is not background: costs more than
// kOutlier robust spreads (1.4826 median absolute deviations) under the sample's median are
// left out. Without that, a query at a sample frame of a clean map (unrelated frames, a
// distinct match) saw its own match in the background, the spread 4x and the head's z a
// third of its usual, and the fit chart answered "no match" for 3-4 queries at every
// sample frame the drive passed (a 3000-frame map of 512-d unit vectors: 32 of 600).
struct Background {
  double mean = 0, spread = 0;
  bool valid() const { return spread > 0; }
};

class BackgroundSample {
 public:
  BackgroundSample(const ReferenceLayout& layout, std::size_t count);
  std::size_t size() const { return frames_.size(); }
  // Costs size() frames; throws when the source gives a non-finite cost.
  Background measure(const QueryCosts& costs) const;
  static constexpr double kOutlier = 4.0;

 private:
  std::vector<FrameRef> frames_;
  mutable std::vector<double> values_, sorted_;  // measure()'s scratch
};

// The best path's fit against the stream's own fit on the map: a control chart for the
// off-map decision (issue 11). The head's raw cost as a z against the query's background
// sample, averaged (0.25 a query), is learned over the stream's sure answers (mean and
// spread); a fit that deviates from it by more than kLimit spreads says the path left the
// map, however far ahead it was. The path margin cannot say so quickly: it sums about
// margin_window queries, and a path that was 177 sigma ahead on the map (the synthetic
// matrix of `seqloc synth matrix`) needs some 50 queries of noise to fall under the threshold.
// Streams whose on-map fit is weak (Nordland's LDB codes: the averaged z about -1.5 on the
// map, -0.5 off it, a spread of 0.7) are left to the path margin: their chart limit lies
// beyond what a path off the map shows. The limits are a standard control chart's, constants
// here rather than config keys.
class FitChart {
 public:
  // Sure answers learned before the chart speaks.
  static constexpr double kMinSamples = 64;
  // Control limit in learned spreads (a 4-sigma chart).
  static constexpr double kLimit = 4;
  // Smallest spread (z units) the chart divides by: a fit learned as constant still
  // allows the background sample's own noise.
  static constexpr double kMinSpread = 0.1;
  // A query's z is clamped to +-kMaxZ before it is averaged: a nearly flat background
  // sample (a blank frame) would otherwise give one huge z that deafens the chart.
  static constexpr float kMaxZ = 20.0f;

  // This query's best path's raw cost; ignored when the background has no spread.
  void add(float raw, const Background& bg);
  bool valid() const { return valid_; }
  float z() const { return z_; }
  // This query's own z (not averaged).
  float query_z() const { return query_z_; }
  double samples() const { return n_; }
  // The margin (sigma units) the fit allows: off_map_margin * (1 + kLimit - deviation) -
  // twice the threshold at kLimit - 1 spreads, the threshold at kLimit; infinite within
  // kLimit - 1 spreads, before kMinSamples sure answers, or without a z this query. The
  // deviation is the smaller of the average z's and this query's own z's.
  float margin(float off_map_margin) const;
  // This query's answer is sure and on the map: its average z joins the learned fit.
  void learn();
  // One query of both searches' off-map rule: add() the head's raw cost, cap the path
  // margin by margin(threshold), learn() when the answer is real and the capped margin is
  // at least twice the threshold; returns the capped margin. The chart must not lock a
  // stream out of the map: when it alone keeps a real head's margin under twice the
  // threshold, while the path margin says sure, for more than `patience` queries in a row
  // (margin_window: by then the path margin's evidence is all from after the change), the
  // fit has changed on the map (a weaker stretch), not left it - the chart forgets what it
  // learned and learns the stream's fit anew.
  float decide(float path_margin, float raw, const Background& bg, bool real, float threshold,
               std::size_t patience);
  void reset() { *this = FitChart(); }
  // The raw-cost z (against the query's background sample) under which a relocalization
  // candidate fits like the stream's own sure answers: the learned fit's mean plus
  // kStandoutLimit spreads. -inf (no candidate stands out) before kMinSamples sure
  // answers, or when that limit does not lie beyond the best chance frame of a map of
  // `frames` frames, -sqrt(2 ln frames) (the extreme of that many normals): on a stream
  // whose own matches are weak (Nordland's LDB codes: -1.6 +- 0.7) no candidate stands out.
  double standout_z(std::size_t frames) const;
  // The band of the stream's own fit a standing-out candidate must lie in (two spreads,
  // about 95% of a normal fit; the chart's kLimit, 4, is for telling a departure). With 4
  // the synthetic matrix's band (-10.4 +- 1.5) reached past its chance extreme (-4.3) and
  // no candidate stood out.
  static constexpr double kStandoutLimit = 2;

 private:
  float z_ = 0, query_z_ = 0;
  bool valid_ = false, fresh_ = false;
  double n_ = 0, mean_ = 0, m2_ = 0;
  std::size_t doubt_ = 0;  // queries in a row the chart alone kept a sure path under 2T
};

// Both searches' off-map decision for a query, one object so that they cannot part: the
// fit chart caps the path margin, and a margin under off_map_margin answers "no match" once
// the stream has had a first clear fix (a margin of twice the threshold). Before it, a low
// margin says the place is ambiguous (a stream's start, a corridor of look-alike frames),
// not that it is unmapped. With off_map_margin 0: the path margin, never off the map.
class OffMapRule {
 public:
  struct Decision {
    float margin = 0;  // the path margin, capped by the chart
    bool off = false;  // answered "no match"
  };
  // `real`: the head is a real node (its cost under the non-match cost).
  Decision decide(float path_margin, float raw, const Background& bg, bool real,
                  const SearchConfig& config);
  const FitChart& fit() const { return fit_; }
  // Whether a candidate whose raw cost is `raw` stands out this query (FitChart::standout_z;
  // never without SearchConfig::standout_entry): it then enters without relocalization_cost.
  bool stands_out(float raw, const Background& bg, std::size_t frames,
                  const SearchConfig& config) const;
  // The same test split for a loop over many candidates of one query: the z limit once
  // (-inf when no candidate can stand out: standout_entry off, or FitChart::standout_z says
  // none), then each raw cost against it.
  double standout_limit(std::size_t frames, const SearchConfig& config) const;
  static bool stands_out(float raw, const Background& bg, double limit);
  void reset() { *this = OffMapRule(); }

 private:
  FitChart fit_;
  bool fixed_ = false;  // the stream has had a clear fix
};

// The transition rules, written once for both searches: every edge out of (from, state)
// within its sequence (E^X) and through its correspondences (E^m), in a fixed order (the
// moves slower, same, faster; the sequence, then each correspondence; steps ascending).
// visit(target frame, target state, transition cost) for each target inside the map; the
// transition is the speed change, the step's deviation from the expected one and, through a
// correspondence, the switch cost - all in sigma units times `sigma`.
template <typename Visit>
void for_each_transition(const ReferenceLayout& layout, const SpeedStates& states,
                         const SearchConfig& config, float sigma, FrameRef from,
                         std::uint16_t state, Visit&& visit) {
  const float pen = config.transition_penalty * sigma;
  const float speed_change = config.speed_change_cost * sigma;
  const std::int64_t len = layout.sequence_length(from.sequence);
  std::size_t nmoves = 0;
  const SpeedStates::Move* moves = states.moves(state, &nmoves);
  const Span<FrameId> corr = layout.correspondences(from.sequence, from.frame);
  for (std::size_t mv = 0; mv < nmoves; ++mv) {
    const SpeedStates::Move& move = moves[mv];
    const float change = move.changed ? speed_change : 0.0f;
    for (int d = config.step_min - 1; d <= config.step_max - 1; ++d) {
      const std::int64_t k = static_cast<std::int64_t>(from.frame) + move.step + d;
      if (k < 0 || k >= len) continue;
      visit(FrameRef{from.sequence, static_cast<std::uint32_t>(k)}, move.state,
            change + pen * static_cast<float>(std::abs(d)));
    }
    for (const FrameId id : corr) {
      const FrameRef to = layout.ref(id);
      const std::int64_t clen = layout.sequence_length(to.sequence);
      for (int d = config.step_min - 1; d <= config.step_max - 1; ++d) {
        const std::int64_t k = static_cast<std::int64_t>(to.frame) + move.step + d;
        if (k < 0 || k >= clen) continue;
        visit(FrameRef{to.sequence, static_cast<std::uint32_t>(k)}, move.state,
              change + pen * static_cast<float>(std::abs(d)) + config.switch_cost * sigma);
      }
    }
  }
}

// Queries after a relocalization candidate from which its path counts as established (an
// alternative for the on-map margin) and no longer passes the node cap.
constexpr std::uint8_t kEstablishedAge = 8;

// Confidence that the query is on the map, from the margin (sigma units, may be inf).
float on_map_confidence(float margin, const SearchConfig& config);

// The margin of a young best path (one a relocalization candidate started in the last
// kEstablishedAge queries) when no established path elsewhere gives one: the previous
// query's margin. An infinite one (the old best path was the only established one) belongs
// to the path the young one replaced; with the off-map decision on it counts as none (0):
// otherwise, after a stretch in which the gate asked for no candidates, a candidate's path
// off the map inherited an infinite margin and was never hidden (tests/test_graph_search
// .cpp, OffMapMargin...). Without the decision it stays the confidence of the stream so far.
float young_head_margin(float previous, const SearchConfig& config);

// Whether `ref` shows another place than `head`: farther than `radius` frames from it in
// its sequence, and from each of its correspondences in theirs.
bool distinct_place(const ReferenceLayout& layout, FrameRef head, FrameRef ref, int radius);

}  // namespace seqloc
