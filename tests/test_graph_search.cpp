// The lazy graph search on constructed cost matrices with known answers, frame by frame,
// and against the exact dynamic-programming search as its oracle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "graph/cost_sources.hpp"
#include "graph/exact_search.hpp"
#include "graph/lazy_search.hpp"
#include "graph_test_util.hpp"
#include "io/error.hpp"

namespace seqloc {
namespace {

using test::TableCosts;

void expect_match(const QueryAnswer& a, std::uint32_t t, std::uint32_t j) {
  EXPECT_TRUE(a.real) << "query " << a.query << " hidden, expected (" << t << ", " << j << ")";
  EXPECT_EQ(a.match.sequence, t) << "query " << a.query;
  EXPECT_EQ(a.match.frame, j) << "query " << a.query;
}

TEST(GraphSearch, FollowsAStraightPath) {
  TableCosts costs(100, {200}, 1);
  for (std::uint32_t q = 0; q < 100; ++q) costs.plant(q, 0, 30 + q);
  PlainLayout layout({200});
  LazySearch search(layout, test::raw_config());
  std::vector<PathEntry> path;
  const auto answers = test::run_lazy(costs, search, layout, &path);
  for (std::uint32_t q = 0; q < 100; ++q) expect_match(answers[q], 0, 30 + q);
  ASSERT_EQ(path.size(), 100u);
  for (std::uint32_t q = 0; q < 100; ++q) {
    EXPECT_EQ(path[q].query, q);
    EXPECT_EQ(path[q].match.frame, 30 + q);
  }
  EXPECT_TRUE(answers[0].used_candidates);
  EXPECT_FALSE(answers[50].used_candidates);
  EXPECT_FALSE(answers[50].lost);
  // Lazy: a handful of costs per query, not the whole map.
  EXPECT_LT(answers[50].evaluations, 40u);
}

TEST(GraphSearch, FollowsSpeedChangesAndStops) {
  // Steps of 1, then a stop of 6 queries, then steps of 2, then 1 again.
  std::vector<std::uint32_t> truth;
  std::uint32_t j = 10;
  for (int q = 0; q < 120; ++q) {
    truth.push_back(j);
    if (q < 30)
      j += 1;
    else if (q < 36)
      j += 0;
    else if (q < 70)
      j += 2;
    else
      j += 1;
  }
  TableCosts costs(truth.size(), {300}, 2);
  for (std::size_t q = 0; q < truth.size(); ++q) costs.plant(q, 0, truth[q]);
  PlainLayout layout({300});
  LazySearch search(layout, test::raw_config());
  const auto answers = test::run_lazy(costs, search, layout);
  for (std::size_t q = 0; q < truth.size(); ++q) expect_match(answers[q], 0, truth[q]);
}

TEST(GraphSearch, StartsInTheMiddleOfTheMap) {
  TableCosts costs(80, {2000}, 3);
  for (std::uint32_t q = 0; q < 80; ++q) costs.plant(q, 0, 1234 + q);
  PlainLayout layout({2000});
  LazySearch search(layout, test::raw_config());
  const auto answers = test::run_lazy(costs, search, layout);
  for (std::uint32_t q = 0; q < 80; ++q) expect_match(answers[q], 0, 1234 + q);
}

TEST(GraphSearch, DetourOffTheMapIsHiddenThenRelocalizes) {
  // Queries 0..39 on frames 100.., 40..59 somewhere the map does not cover, 60.. back on
  // the map at frame 700.
  TableCosts costs(100, {1000}, 4);
  for (std::uint32_t q = 0; q < 40; ++q) costs.plant(q, 0, 100 + q);
  for (std::uint32_t q = 60; q < 100; ++q) costs.plant(q, 0, 700 + (q - 60));
  PlainLayout layout({1000});
  LazySearch search(layout, test::raw_config());
  const auto answers = test::run_lazy(costs, search, layout);
  for (std::uint32_t q = 0; q < 40; ++q) expect_match(answers[q], 0, 100 + q);
  for (std::uint32_t q = 40; q < 60; ++q) EXPECT_FALSE(answers[q].real) << "query " << q;
  EXPECT_TRUE(answers[45].lost);
  for (std::uint32_t q = 60; q < 100; ++q) expect_match(answers[q], 0, 700 + (q - 60));
  EXPECT_TRUE(answers[60].relocalized);
  EXPECT_TRUE(answers[60].used_candidates);
}

TEST(GraphSearch, CandidatePathSurvivesTheNodeCapUntilItOvertakes) {
  // The search starts on a fair wrong route (frames 10.., cost 0.25 on and beside it, so it
  // is never lost); the true route (frames 500.., cost 0.1) is offered as a candidate from
  // query 5 on. The wrong route's own nodes fill the cap of 3 and the candidate enters
  // relocalization_cost above them: only the grace beyond the cap lets its path live the
  // few queries it needs to overtake.
  TableCosts costs(40, {1000}, 6);
  for (std::uint32_t q = 0; q < 40; ++q) {
    costs.plant(q, 0, 10 + q, 0.25f, 0.25f);
    costs.plant(q, 0, 500 + q, 0.1f, 0.4f);
  }
  PlainLayout layout({1000});
  SearchConfig cfg = test::raw_config();
  cfg.max_nodes = 3;
  cfg.relocalization_cost = 4.0f;
  cfg.relocalization_interval = 1;
  LazySearch search(layout, cfg);
  std::vector<QueryAnswer> answers;
  for (std::uint32_t q = 0; q < 40; ++q) {
    costs.set_query(q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates()) cands.push_back({0, q < 5 ? 10 + q : 500 + q});
    answers.push_back(search.step(costs, cands));
    EXPECT_LE(answers.back().nodes, cfg.max_nodes + cfg.relocalization_candidates);
  }
  EXPECT_EQ(answers[4].match.frame, 14u);
  for (std::uint32_t q = 20; q < 40; ++q) expect_match(answers[q], 0, 500 + q);
}

TEST(GraphSearch, RepeatedLoopIsRelocalizedWithoutWrongAnswers) {
  // The reference drove A (0..49), a loop B (50..99), then C (100..149). The query
  // drives A, the loop twice, then C: after the first loop it jumps back from frame 99
  // to 50, which no fan-out edge allows. Answers may turn hidden while it is lost, but
  // never wrong, and it is back within lost_window + 2 queries.
  std::vector<std::uint32_t> truth;
  for (std::uint32_t j = 0; j < 100; ++j) truth.push_back(j);
  for (std::uint32_t j = 50; j < 150; ++j) truth.push_back(j);
  TableCosts costs(truth.size(), {150}, 5);
  for (std::size_t q = 0; q < truth.size(); ++q) costs.plant(q, 0, truth[q]);
  PlainLayout layout({150});
  const SearchConfig cfg = test::raw_config();
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout);
  std::size_t hidden_after_jump = 0;
  for (std::size_t q = 0; q < truth.size(); ++q) {
    if (!answers[q].real) {
      EXPECT_GE(q, 100u) << "hidden before the jump";
      EXPECT_LT(q, 100u + cfg.lost_window + 2) << "not back after the jump";
      ++hidden_after_jump;
      continue;
    }
    expect_match(answers[q], 0, truth[q]);
  }
  EXPECT_LE(hidden_after_jump, static_cast<std::size_t>(cfg.lost_window + 1));
}

TEST(GraphSearch, CrossesFromOneSequenceToAnotherThroughCorrespondences) {
  // Places 0..149. Sequence 0 covers places 0..99 (frame = place), sequence 1 covers
  // places 50..149 (frame = place - 50). The query drives every place once; where both
  // sequences cover a place, either is right. Sequence 0 ends at place 99: only the
  // correspondence edges let the path go on in sequence 1 without getting lost.
  std::vector<std::pair<FrameRef, FrameRef>> links;
  for (std::uint32_t p = 50; p < 100; ++p) links.push_back({{0, p}, {1, p - 50}});
  LinkedLayout layout({100, 100}, links);
  TableCosts costs(150, {100, 100}, 6);
  for (std::uint32_t p = 0; p < 150; ++p) {
    if (p < 100) costs.plant(p, 0, p, 0.1f);
    if (p >= 50) costs.plant(p, 1, p - 50, 0.12f);
  }
  LazySearch search(layout, test::raw_config());
  const auto answers = test::run_lazy(costs, search, layout);
  for (std::uint32_t p = 0; p < 150; ++p) {
    const QueryAnswer& a = answers[p];
    ASSERT_TRUE(a.real) << "place " << p;
    const std::uint32_t place = a.match.sequence == 0 ? a.match.frame : a.match.frame + 50;
    EXPECT_EQ(place, p) << "query " << p << " answered (" << a.match.sequence << ", "
                        << a.match.frame << ")";
    if (p >= 100) {
      EXPECT_EQ(a.match.sequence, 1u);
    }
    EXPECT_FALSE(a.used_candidates && p > 0) << "needed relocalization at place " << p;
  }
  // The same drive without the correspondences gets lost at the end of sequence 0.
  PlainLayout unlinked({100, 100});
  LazySearch blind(unlinked, test::raw_config());
  const auto blind_answers = test::run_lazy(costs, blind, unlinked);
  bool relocalized = false;
  for (std::uint32_t p = 100; p < 150; ++p) relocalized |= blind_answers[p].used_candidates;
  EXPECT_TRUE(relocalized);
}

TEST(GraphSearch, FollowsTheSequenceWhoseConditionMatches) {
  // Two sequences of the same 120 places (summer, winter), linked frame to frame. The
  // query matches summer well in its first half and winter well in its second half
  // (the other sequence only weakly). Every answer is the right place; in each half the
  // answers move to the better-matching sequence within three queries.
  std::vector<std::pair<FrameRef, FrameRef>> links;
  for (std::uint32_t p = 0; p < 120; ++p) links.push_back({{0, p}, {1, p}});
  LinkedLayout layout({120, 120}, links);
  TableCosts costs(120, {120, 120}, 7);
  for (std::uint32_t p = 0; p < 120; ++p) {
    const bool summer = p < 60;
    costs.plant(p, 0, p, summer ? 0.05f : 0.25f, summer ? 0.4f : 0.5f);
    costs.plant(p, 1, p, summer ? 0.25f : 0.05f, summer ? 0.5f : 0.4f);
  }
  LazySearch search(layout, test::raw_config());
  const auto answers = test::run_lazy(costs, search, layout);
  for (std::uint32_t p = 0; p < 120; ++p) {
    ASSERT_TRUE(answers[p].real) << p;
    EXPECT_EQ(answers[p].match.frame, p) << p;
    if (p < 60) {
      EXPECT_EQ(answers[p].match.sequence, 0u) << p;
    }
    if (p >= 63) {
      EXPECT_EQ(answers[p].match.sequence, 1u) << p;
    }
  }
}

// The oracle: with nothing pruned (tiny expansion rate, no node cap, every frame a
// candidate) the lazy search is the exact search, answer for answer.
// The two searches step by step on `costs`, every frame a candidate for the lazy one; the
// lazy search's answers into `out`.
// Margins (and confidences) to 4 ULPs, or within `margin_tolerance` when it is positive.
void compare_lazy_exact(SearchConfig cfg, const ReferenceLayout& layout, TableCosts& costs,
                        std::vector<QueryAnswer>* out = nullptr, float margin_tolerance = 0);

void expect_lazy_equals_exact(SearchConfig cfg, std::uint64_t seed) {
  std::vector<std::pair<FrameRef, FrameRef>> links;
  for (std::uint32_t p = 0; p < 60; p += 3) links.push_back({{0, p + 10}, {1, p}});
  LinkedLayout layout({90, 70}, links);
  TableCosts costs(80, {90, 70}, seed);
  for (std::uint32_t q = 0; q < 40; ++q) costs.plant(q, 0, 5 + q, 0.3f, 0.5f);
  for (std::uint32_t q = 50; q < 80; ++q) costs.plant(q, 1, 20 + q - 50, 0.3f, 0.5f);
  compare_lazy_exact(cfg, layout, costs);
}

void compare_lazy_exact(SearchConfig cfg, const ReferenceLayout& layout, TableCosts& costs,
                        std::vector<QueryAnswer>* out, float margin_tolerance) {
  cfg.expansion_rate = 1e-6f;
  cfg.max_nodes = 1000000;
  cfg.max_lag = 1000;
  LazySearch lazy(layout, cfg);
  ExactSearch exact(layout, cfg);
  std::vector<FrameRef> all;
  for (std::uint32_t t = 0; t < layout.sequence_count(); ++t)
    for (std::uint32_t j = 0; j < layout.sequence_length(t); ++j) all.push_back({t, j});
  for (std::size_t q = 0; q < costs.queries(); ++q) {
    costs.set_query(q);
    const QueryAnswer a = lazy.step(costs, all);
    const QueryAnswer b = exact.step(costs);
    if (out) out->push_back(a);
    ASSERT_EQ(a.match, b.match) << "query " << q;
    ASSERT_EQ(a.real, b.real) << "query " << q;
    ASSERT_EQ(a.lost, b.lost) << "query " << q;
    ASSERT_FLOAT_EQ(a.accumulated, b.accumulated) << "query " << q;
    if (std::isinf(a.margin) || std::isinf(b.margin)) {
      ASSERT_EQ(a.margin, b.margin) << "query " << q;
    } else if (margin_tolerance > 0) {
      ASSERT_NEAR(a.margin, b.margin, margin_tolerance) << "query " << q;
      ASSERT_NEAR(a.confidence, b.confidence, margin_tolerance) << "query " << q;
    } else {
      ASSERT_FLOAT_EQ(a.margin, b.margin) << "query " << q;
    }
    if (margin_tolerance <= 0) {
      ASSERT_FLOAT_EQ(a.confidence, b.confidence) << "query " << q;
    }
    ASSERT_EQ(a.speed.num, b.speed.num) << "query " << q;
    ASSERT_EQ(a.speed.den, b.speed.den) << "query " << q;
    // Their ranked hypotheses are the same frames in the same order, the answer first.
    std::vector<Hypothesis> hl, he;
    lazy.ranked(10, hl);
    exact.ranked(10, he);
    ASSERT_EQ(hl.size(), 10u) << "query " << q;
    ASSERT_EQ(he.size(), 10u) << "query " << q;
    EXPECT_EQ(hl[0].ref, a.match);
    EXPECT_FLOAT_EQ(hl[0].accumulated, a.accumulated);
    for (std::size_t i = 0; i < hl.size(); ++i) {
      EXPECT_EQ(hl[i].ref, he[i].ref) << "query " << q << " rank " << i;
      EXPECT_FLOAT_EQ(hl[i].accumulated, he[i].accumulated);
      if (i > 0) {
        EXPECT_LE(hl[i - 1].accumulated, hl[i].accumulated);
      }
    }
  }
  const auto lp = lazy.finish();
  const auto ep = exact.final_path();
  ASSERT_EQ(lp.size(), ep.size());
  for (std::size_t q = 0; q < lp.size(); ++q) {
    EXPECT_EQ(lp[q].query, ep[q].query);
    EXPECT_EQ(lp[q].match, ep[q].match) << "final path at query " << q;
  }
}

TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedRawCosts) {
  expect_lazy_equals_exact(test::raw_config(), 11);
}

TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedLocalContrast) {
  SearchConfig cfg = test::raw_config();
  cfg.normalisation = CostNormalisation::LocalContrast;
  cfg.sigma = 0;
  cfg.non_match_cost = -1.0f;
  cfg.step_min = -2;
  cfg.step_max = 3;
  expect_lazy_equals_exact(cfg, 12);
}

// The speed model: (frame, speed, phase) states, the contrast floor from the background
// sample and the on-map margin, all shared by both searches.
SearchConfig speed_config() {
  SearchConfig cfg = test::raw_config();
  cfg.speeds = default_speeds();
  cfg.speed_change_cost = 2.0f;
  cfg.background_frames = 16;
  cfg.off_map_margin = 0.0f;  // the margin gives the confidence; no query is off the map
  // Between a weak match (0.3 - 0.45) and the background (0.6 - 1): a path of hidden nodes
  // must cost more than a true one, or every path elsewhere is as good (margin 0).
  cfg.non_match_cost = 0.55f;
  return cfg;
}

TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedSpeedModelRawCosts) {
  expect_lazy_equals_exact(speed_config(), 13);
}

// With the off-map decision (the world's queries 40-49 match nothing): the two searches share
// the margin's rules (young_head_margin included) and hide the same queries.
TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedWithTheOffMapDecision) {
  for (float threshold : {1.0f, 2.0f, 4.0f}) {
    SCOPED_TRACE(threshold);
    SearchConfig cfg = speed_config();
    cfg.off_map_margin = threshold;
    expect_lazy_equals_exact(cfg, 17);
  }
}

TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedSpeedModelWithEntryCost) {
  SearchConfig cfg = speed_config();
  cfg.speed_entry_cost = 1.5f;  // a path entering at another speed than 1 pays for it
  expect_lazy_equals_exact(cfg, 15);
}

// The frame left out of its own window (the default's contrast): a clean match is measured
// by the other frames alone, clamped to 2 sqrt(n - 1); counted in, it can never pass
// -sqrt(n - 1).
TEST(LocalContrast, LeftOutTheCentreIsMeasuredByTheOtherFramesAlone) {
  std::vector<float> w(17);
  for (std::size_t k = 0; k < w.size(); ++k) w[k] = k % 2 == 0 ? 1.0f : 0.9f;
  w[8] = 0.75f;  // the centre; the other 16 are eight 1.0 and eight 0.9
  // The others: mean 0.95, spread 0.05, so (0.75 - 0.95) / 0.05 = -4.
  EXPECT_NEAR(local_contrast(w.data(), w.size(), 8, 0.0, true), -4.0f, 1e-4f);
  const float counted_in = local_contrast(w.data(), w.size(), 8, 0.0, false);
  EXPECT_GT(counted_in, -4.0f);  // -sqrt(16) is its bound
  EXPECT_LT(counted_in, -2.5f);  // -2.79: the centre inflates its own spread
  // A floor larger than the others' spread divides instead.
  EXPECT_NEAR(local_contrast(w.data(), w.size(), 8, 0.1, true), -2.0f, 1e-4f);
  // A cleaner match reaches the clamp, -2 sqrt(16).
  w[8] = 0.2f;
  EXPECT_EQ(local_contrast(w.data(), w.size(), 8, 0.0, true), -8.0f);
  EXPECT_EQ(local_contrast(w.data(), w.size(), 8, 0.0, false),
            local_contrast(w.data(), w.size(), 8, 0.0));  // counted in is the plain default
  // Other frames all alike and no floor: nothing to measure the centre by.
  std::vector<float> flat(11, 0.5f);
  flat[5] = 0.1f;
  EXPECT_EQ(local_contrast(flat.data(), flat.size(), 5, 0.0, true), 0.0f);
  EXPECT_NEAR(local_contrast(flat.data(), flat.size(), 5, 0.1, true), -4.0f, 1e-4f);
  // A mismatch is clamped on the other side too.
  w[8] = 3.0f;
  EXPECT_EQ(local_contrast(w.data(), w.size(), 8, 0.0, true), 8.0f);
}

TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedLeftOutContrast) {
  SearchConfig cfg = speed_config();
  cfg.normalisation = CostNormalisation::LocalContrast;
  cfg.contrast_floor = 1.0f;
  cfg.contrast_leave_one_out = true;
  cfg.sigma = 0;
  cfg.non_match_cost = -1.0f;
  cfg.transition_penalty = 4.0f;
  cfg.speed_change_cost = 4.0f;
  expect_lazy_equals_exact(cfg, 16);
}

TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedSpeedModelLocalContrast) {
  SearchConfig cfg = speed_config();
  cfg.normalisation = CostNormalisation::LocalContrast;
  cfg.contrast_floor = 1.0f;
  cfg.sigma = 0;
  cfg.non_match_cost = -1.0f;
  cfg.transition_penalty = 4.0f;
  cfg.speed_change_cost = 4.0f;
  expect_lazy_equals_exact(cfg, 14);
}

// A drive whose speed changes between 1/4 and 4 frames a query: the speed model follows it,
// the constant-speed model cannot.
std::vector<std::uint32_t> varying_speed_truth() {
  const std::vector<std::pair<double, int>> segments = {
      {1.0, 30}, {0.5, 30}, {2.0, 30}, {1.5, 30}, {3.0, 20}, {0.25, 40}, {4.0, 15}, {1.0, 20}};
  std::vector<std::uint32_t> truth;
  double pos = 20;
  for (const auto& [v, n] : segments)
    for (int k = 0; k < n; ++k) {
      truth.push_back(static_cast<std::uint32_t>(std::floor(pos + 1e-9)));
      pos += v;
    }
  return truth;
}

std::size_t right_answers(const std::vector<std::uint32_t>& truth, SearchConfig cfg) {
  const std::uint32_t len = truth.back() + 40;
  TableCosts costs(truth.size(), {len}, 21);
  // A weak match (0.3, neighbours 0.45, background U(0.6, 1)): a constant-speed path
  // cannot follow a speed 2 stretch by hidden nodes and relocalization alone.
  for (std::size_t q = 0; q < truth.size(); ++q) costs.plant(q, 0, truth[q], 0.3f, 0.45f);
  PlainLayout layout({len});
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout);
  std::size_t right = 0;
  for (std::size_t q = 0; q < truth.size(); ++q)
    right += answers[q].real && std::abs(static_cast<long>(answers[q].match.frame) -
                                         static_cast<long>(truth[q])) <= 1;
  return right;
}

TEST(GraphSearch, SpeedModelFollowsSpeedsFromAQuarterToFour) {
  const auto truth = varying_speed_truth();
  const std::size_t with_speeds = right_answers(truth, speed_config());
  SearchConfig constant = test::raw_config();
  const std::size_t without = right_answers(truth, constant);
  // Measured: 204 and 162 of 215.
  EXPECT_GE(with_speeds, truth.size() * 93 / 100) << "of " << truth.size();
  EXPECT_LT(without, truth.size() * 80 / 100) << "of " << truth.size();
}

// `per_query` decoys in every query of sequence 0: single frames anywhere, drawn from a
// generator seeded with `seed`, at 0.15 (stronger than a planted path's usual match).
void plant_decoys(TableCosts& costs, std::uint32_t seed, int per_query) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::uint32_t> frame(0, costs.lengths()[0] - 1);
  for (std::size_t q = 0; q < costs.queries(); ++q)
    for (int k = 0; k < per_query; ++k) costs.plant(q, 0, frame(rng), 0.15f, 1.0f);
}

// On the map (frames 10..) for 50 queries, 60 queries of background only, then back at
// frame 200 for 50. Decoys: single frames anywhere that look like matches (repeated
// structure), which the candidate scan returns beside the true frame, so paths elsewhere
// exist to compare with.
TableCosts off_map_world() {
  TableCosts costs(160, {400}, 31);
  plant_decoys(costs, 5, 4);
  for (std::uint32_t q = 0; q < 50; ++q) costs.plant(q, 0, 10 + q);
  for (std::uint32_t q = 110; q < 160; ++q) costs.plant(q, 0, 200 + (q - 110));
  return costs;
}

TEST(GraphSearch, SpeedModelMarginIsHighOnTheMapLowOffItAndThePathComesBack) {
  const std::size_t n = 160;
  TableCosts costs = off_map_world();
  PlainLayout layout({400});
  SearchConfig cfg = speed_config();
  cfg.non_match_cost = 10.0f;  // no node is hidden by its cost
  // Candidates every 2 queries: the paths elsewhere that the margin is measured against.
  cfg.relocalization_interval = 2;
  cfg.relocalization_confidence = 0.0f;  // on the fixed schedule, not only when unsure
  {
    // With the gate (the default) a sure path asks no candidates, so off the map nothing
    // contradicts it; the rise of its node costs asks for them, and the path comes back.
    SearchConfig gated = cfg;
    gated.relocalization_confidence = SearchConfig{}.relocalization_confidence;
    ASSERT_GT(gated.relocalization_confidence, 0.0f);
    LazySearch s(layout, gated);
    const auto a = test::run_lazy(costs, s, layout);
    std::size_t right = 0, asked_off = 0;
    for (std::size_t q = 115; q < n; ++q) right += a[q].real && a[q].match.frame == 200 + (q - 110);
    for (std::size_t q = 50; q < 110; ++q) asked_off += a[q].used_candidates;
    EXPECT_EQ(right, n - 115);
    EXPECT_GT(asked_off, 10u);
  }
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout);
  auto mean_confidence = [&](std::size_t a, std::size_t b) {
    double sum = 0;
    for (std::size_t q = a; q < b; ++q) sum += answers[q].confidence;
    return sum / static_cast<double>(b - a);
  };
  const double on = mean_confidence(30, 50), off = mean_confidence(70, 110);
  const double back = mean_confidence(140, 160);
  EXPECT_GT(on, 0.99);
  EXPECT_GT(back, 0.99);
  EXPECT_LT(off, on - 0.02);
  // Off the map the best path is only a little ahead of paths elsewhere; on it, far.
  std::vector<float> off_margins;
  for (std::size_t q = 70; q < 110; ++q) off_margins.push_back(answers[q].margin);
  std::sort(off_margins.begin(), off_margins.end());
  EXPECT_LT(off_margins[off_margins.size() / 2], 6.0f);
  for (std::size_t q = 30; q < 50; ++q) EXPECT_GT(answers[q].margin, 20.0f) << q;
  std::size_t right_on = 0;
  for (std::size_t q = 115; q < n; ++q)
    right_on += answers[q].real && answers[q].match.frame == 200 + (q - 110);
  EXPECT_EQ(right_on, n - 115);
  for (const auto& a : answers) {
    EXPECT_GE(a.confidence, 0.0f);
    EXPECT_LE(a.confidence, 1.0f);
  }
}

// On the fixed schedule and with the gate (candidates only when unsure, when the last answer
// was "no match" or when the best path's evidence broke off). With the gate the young path
// of a candidate off the map used to inherit the infinite margin of the sure path it
// replaced and was never hidden (0 of 50): young_head_margin.
class OffMapMargin : public ::testing::TestWithParam<float> {};

TEST_P(OffMapMargin, AnswersNoMatchOffTheMapAndRealBackOnIt) {
  const std::size_t n = 160;
  TableCosts costs = off_map_world();  // with the margin as a decision
  PlainLayout layout({400});
  SearchConfig cfg = speed_config();
  cfg.non_match_cost = 10.0f;
  cfg.relocalization_interval = 2;
  cfg.off_map_margin = 8.0f;
  cfg.relocalization_confidence = GetParam();
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout);
  std::size_t hidden_off = 0, right_on = 0, right_back = 0;
  for (std::size_t q = 60; q < 110; ++q) hidden_off += !answers[q].real;
  for (std::size_t q = 20; q < 50; ++q) right_on += answers[q].real && answers[q].match.frame == 10 + q;
  // Back on the map within 10 queries (measured: 8; the margin must grow past 8 sigma).
  for (std::size_t q = 120; q < n; ++q)
    right_back += answers[q].real && answers[q].match.frame == 200 + (q - 110);
  EXPECT_GE(hidden_off, 40u);  // of 50
  EXPECT_EQ(right_on, 30u);
  EXPECT_EQ(right_back, n - 120);
  // A hidden answer off the map is more sure than not that there is no match.
  std::size_t sure = 0;
  for (std::size_t q = 60; q < 110; ++q) sure += !answers[q].real && answers[q].confidence > 0.5f;
  EXPECT_GE(sure, 40u);
}

INSTANTIATE_TEST_SUITE_P(GraphSearch, OffMapMargin, ::testing::Values(0.0f, 0.9f),
                         [](const auto& info) {
                           return info.param > 0 ? std::string("Gate") : std::string("Schedule");
                         });

// 120 queries on the map (frames 10..) with strong matches, so the best path is far ahead
// of every path elsewhere, 40 queries of background only, then back at frame 250 for 40.
TableCosts far_ahead_world() {
  TableCosts costs(200, {300}, 41);
  for (std::uint32_t q = 0; q < 120; ++q) costs.plant(q, 0, 10 + q);
  for (std::uint32_t q = 160; q < 200; ++q) costs.plant(q, 0, 250 + (q - 160));
  return costs;
}

// The default model (default_search_config(), configs/default.yaml): local contrast, so that
// a path off the map is not hidden by its node costs (the background's best frames look as
// good as any), only by the margin.
SearchConfig far_ahead_config() { return default_search_config(); }

// The path margin sums about margin_window queries, so a path far ahead on the map stays
// ahead for long after the drive left it; the fit chart (FitChart) sees at once that its
// costs no longer look like the stream's own on the map.
class FarAhead : public ::testing::TestWithParam<float> {};

TEST_P(FarAhead, LeavingTheMapIsNoMatchWithinAFewQueries) {
  TableCosts costs = far_ahead_world();
  PlainLayout layout({300});
  SearchConfig cfg = far_ahead_config();
  cfg.relocalization_confidence = GetParam();
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout, nullptr, true);
  std::size_t right_on = 0, hidden_off = 0, right_back = 0;
  for (std::size_t q = 20; q < 120; ++q) right_on += answers[q].real && answers[q].match.frame == 10 + q;
  for (std::size_t q = 120; q < 160; ++q) hidden_off += !answers[q].real;
  for (std::size_t q = 170; q < 200; ++q)
    right_back += answers[q].real && answers[q].match.frame == 250 + (q - 160);
  EXPECT_EQ(right_on, 100u);
  // Measured: 40 of 40 (8 without the chart, whose path margin stays infinite).
  EXPECT_GE(hidden_off, 36u);  // of 40
  EXPECT_EQ(right_back, 30u);
}

// The fit chart's standout band: a candidate whose raw cost fits like the stream's own sure
// answers (within kStandoutLimit learned spreads) stands out, but only where those answers
// lie beyond the map's chance extreme, -sqrt(2 ln frames).
TEST(FitChart, ACandidateStandsOutOnlyWhereTheStreamsMatchesCannotBeChance) {
  SearchConfig cfg = default_search_config();
  ASSERT_TRUE(cfg.standout_entry);
  const Background bg{0.0, 1.0};  // raw costs are z values
  auto learned = [&](float z, std::size_t answers) {
    OffMapRule rule;
    for (std::size_t q = 0; q < answers; ++q) rule.decide(INFINITY, z, bg, true, cfg);
    return rule;
  };
  const OffMapRule clean = learned(-10.0f, 100);  // the fit -10, spread the floor 0.1
  EXPECT_NEAR(clean.fit().standout_z(10000), -10.0 + FitChart::kStandoutLimit * 0.1, 1e-4);
  EXPECT_TRUE(clean.stands_out(-9.9f, bg, 10000, cfg));
  EXPECT_FALSE(clean.stands_out(-9.0f, bg, 10000, cfg));  // outside the band
  EXPECT_FALSE(clean.stands_out(-4.5f, bg, 10000, cfg));  // the best chance frame's look
  // Weak matches (Nordland's LDB fit, -1.6): within the chance extreme, nothing stands out.
  EXPECT_TRUE(std::isinf(learned(-1.6f, 100).fit().standout_z(1200)));
  EXPECT_FALSE(learned(-1.6f, 100).stands_out(-20.0f, bg, 1200, cfg));
  // Before kMinSamples sure answers, or with the rule off: nothing.
  EXPECT_FALSE(learned(-10.0f, 10).stands_out(-10.0f, bg, 10000, cfg));
  SearchConfig off = cfg;
  off.standout_entry = false;
  EXPECT_FALSE(clean.stands_out(-10.0f, bg, 10000, off));
}

// Back on the map after the far-ahead world's detour: a candidate that stands out enters
// without relocalization_cost and the return is answered sooner.
TEST(GraphSearch, AStandingOutCandidateComesBackSooner) {
  auto first_back = [](bool standout) {
    TableCosts costs = far_ahead_world();
    PlainLayout layout({300});
    SearchConfig cfg = far_ahead_config();
    cfg.standout_entry = standout;
    LazySearch search(layout, cfg);
    const auto a = test::run_lazy(costs, search, layout, nullptr, true);
    for (std::size_t q = 160; q < a.size(); ++q)
      if (a[q].real && a[q].match.frame == 250 + (q - 160)) return q;
    return a.size();
  };
  const std::size_t with = first_back(true), without = first_back(false);
  std::printf("first right answer after the return at 160: standing out %zu, not %zu\n", with, without);
  EXPECT_LT(with, without);
  EXPECT_LE(with, 162u);
}

INSTANTIATE_TEST_SUITE_P(GraphSearch, FarAhead, ::testing::Values(0.0f, 0.9f),
                         [](const auto& info) {
                           return info.param > 0 ? std::string("Gate") : std::string("Schedule");
                         });

// A stretch on the map whose matches weaken at once (0.1 -> 0.45 among a background of
// 0.6 - 1): the fit chart takes it for leaving the map, but the path margin stays sure, and
// after margin_window queries the chart learns the new fit - the stream is not locked out.
TEST_P(FarAhead, AWeakerStretchOnTheMapIsNotLockedOut) {
  TableCosts costs(300, {330}, 43);
  for (std::uint32_t q = 0; q < 120; ++q) costs.plant(q, 0, 10 + q);
  for (std::uint32_t q = 120; q < 300; ++q) costs.plant(q, 0, 10 + q, 0.45f, 0.55f);
  PlainLayout layout({330});
  SearchConfig cfg = far_ahead_config();
  cfg.relocalization_confidence = GetParam();
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout, nullptr, true);
  std::size_t right_weak = 0, right_late = 0;
  for (std::size_t q = 120; q < 300; ++q) right_weak += answers[q].real && answers[q].match.frame == 10 + q;
  for (std::size_t q = 240; q < 300; ++q) right_late += answers[q].real && answers[q].match.frame == 10 + q;
  // Measured: 79 of 180 (101 hidden: the patience and one), 0 without the patience rule.
  EXPECT_GE(right_weak, 60u);  // of 180
  EXPECT_EQ(right_late, 60u);
}

// The fit chart is one rule of both searches: they hide the same queries.
TEST(GraphSearch, EqualsTheExactSearchWhenNothingIsPrunedWithTheFitChart) {
  TableCosts costs = far_ahead_world();
  PlainLayout layout({300});
  std::vector<QueryAnswer> answers;
  SearchConfig cfg = far_ahead_config();
  // The exact search relaxes relocalization edges only while lost (and lost_window queries
  // after), the rule of relocalization_interval 0; no query history for traced candidates.
  cfg.relocalization_interval = 0;
  cfg.relocalization_trace = 0;
  // The margin is a difference of two recent costs, sums over about margin_window (100)
  // queries that the searches add up in their own order: equal to the rounding of those
  // sums (measured: 2e-5 apart at most), not to 4 ULPs of the difference.
  compare_lazy_exact(cfg, layout, costs, &answers, 1e-4f);
  ASSERT_EQ(answers.size(), costs.queries());
  std::size_t hidden_off = 0;
  for (std::size_t q = 120; q < 160; ++q) hidden_off += !answers[q].real;
  EXPECT_GE(hidden_off, 36u);  // measured 40 (5 without the chart)
}

// The chart itself: silent until it has learned kMinSamples sure answers, silent within
// kLimit - 1 learned spreads, then the margin off_map_margin * (1 + kLimit - deviation).
// The background sample leaves out the frames the query matches (costs beyond
// BackgroundSample::kOutlier robust spreads under the median) and keeps everything else:
// mean and spread are those of the other frames, as if the match were not sampled.
TEST(BackgroundSample, LeavesOutTheQuerysOwnMatch) {
  PlainLayout layout({64});
  BackgroundSample sample(layout, 64);
  ASSERT_EQ(sample.size(), 64u);
  TableCosts costs(1, {64}, 5);  // background U(0.6, 1)
  costs.set_query(0);
  auto plain = [&](bool skip_match) {
    double sum = 0, ss = 0, n = 0;
    for (std::uint32_t j = 0; j < 64; ++j)
      if (!(skip_match && j == 30)) sum += costs.at(0, 0, j), n += 1;
    const double mean = sum / n;
    for (std::uint32_t j = 0; j < 64; ++j)
      if (!(skip_match && j == 30)) ss += (costs.at(0, 0, j) - mean) * (costs.at(0, 0, j) - mean);
    return Background{mean, std::sqrt(ss / n)};
  };
  // No frame stands out: every one counts.
  Background got = sample.measure(costs);
  Background want = plain(false);
  EXPECT_NEAR(got.mean, want.mean, 1e-9);
  EXPECT_NEAR(got.spread, want.spread, 1e-9);
  // A match at frame 30 (its neighbours left as they are).
  costs.plant(0, 0, 30, 0.05f, 1.0f);
  got = sample.measure(costs);
  want = plain(true);
  EXPECT_NEAR(got.mean, want.mean, 1e-9);
  EXPECT_NEAR(got.spread, want.spread, 1e-9);
  EXPECT_GT(plain(false).spread, 1.2 * got.spread);  // what the match did to the spread
  // A flat sample (MAD 0) keeps every frame; its spread is then that of the odd ones.
  TableCosts flat(1, {64}, 5, 0.5f, 0.5f);
  flat.set_query(0);
  flat.plant(0, 0, 10, 0.1f, 0.5f);
  got = sample.measure(flat);
  EXPECT_NEAR(got.mean, (63 * 0.5 + 0.1) / 64, 1e-6);
  EXPECT_GT(got.spread, 0.0);
}

TEST(FitChart, SpeaksOnlyBeyondItsLimitOfTheStreamsOwnFit) {
  const Background bg{1.0, 2.0};  // z = (raw - 1) / 2
  FitChart chart;
  EXPECT_FALSE(chart.valid());
  EXPECT_TRUE(std::isinf(chart.margin(5.0f)));
  for (int k = 0; k < FitChart::kMinSamples - 1; ++k) {
    chart.add(-9.0f, bg);  // z = -5, every time: the average too
    chart.learn();
  }
  EXPECT_FLOAT_EQ(chart.z(), -5.0f);
  chart.add(19.0f, bg);  // z = 9: the average -5 + 0.25 * 14 = -1.5
  EXPECT_FLOAT_EQ(chart.z(), -1.5f);
  EXPECT_TRUE(std::isinf(chart.margin(5.0f))) << "one sure answer short of speaking";
  // The 64th sure answer; the spread learned is 0, so the chart divides by kMinSpread.
  chart.reset();
  for (int k = 0; k < FitChart::kMinSamples; ++k) {
    chart.add(-9.0f, bg);
    chart.learn();
  }
  EXPECT_TRUE(std::isinf(chart.margin(5.0f)));
  // Deviations of 2.8 and 4.5 spreads (0.1): silent, then 5 * (1 + 4 - 4.5) = 2.5.
  FitChart near = chart;
  near.add(-9.0f + 4 * 2 * 0.28f, bg);  // the average moves a quarter of 1.12 z
  EXPECT_NEAR(near.z(), -5.0f + 0.28f, 1e-5f);
  EXPECT_TRUE(std::isinf(near.margin(5.0f)));
  FitChart far = chart;
  far.add(-9.0f + 4 * 2 * 0.45f, bg);
  EXPECT_NEAR(far.margin(5.0f), 2.5f, 1e-3f);
  EXPECT_NEAR(far.margin(8.0f), 4.0f, 1e-3f);
  // Better than the learned fit is never a reason for "no match".
  FitChart better = chart;
  better.add(-30.0f, bg);
  EXPECT_TRUE(std::isinf(better.margin(5.0f)));
  // A query without a background spread says nothing, and leaves the average as it was.
  FitChart flat = far;
  flat.add(100.0f, Background{1.0, 0.0});
  EXPECT_TRUE(std::isinf(flat.margin(5.0f)));
  EXPECT_FLOAT_EQ(flat.z(), far.z());
  const double learned = flat.samples();
  flat.learn();  // nothing to learn either
  EXPECT_EQ(flat.samples(), learned);
  flat.add(-9.0f + 4 * 2 * 0.45f, bg);
  EXPECT_LT(flat.margin(5.0f), 5.0f);
  // One huge z (a nearly flat background sample) is clamped to kMaxZ before it is averaged.
  FitChart huge = chart;
  huge.add(1e9f, bg);
  EXPECT_FLOAT_EQ(huge.z(), -5.0f + 0.25f * (FitChart::kMaxZ + 5.0f));
  // A fit learned as wide allows the same move: inputs of z -3 and -7 in turn swing the
  // average about -5 by some 0.3, a learned spread of about 0.37 instead of the floor's 0.1.
  FitChart wide;
  for (int k = 0; k < 2 * FitChart::kMinSamples; ++k) {
    wide.add(k % 2 ? -5.0f : -13.0f, bg);
    wide.learn();
  }
  FitChart moved = wide;
  moved.add(-9.0f + 4 * 2 * 0.45f, bg);
  EXPECT_TRUE(std::isinf(moved.margin(5.0f)));
  // reset() forgets what was learned.
  far.reset();
  far.add(19.0f, bg);
  EXPECT_TRUE(std::isinf(far.margin(5.0f)));
}

// decide(): the chart caps the path margin, learns only from real answers it leaves sure,
// and does not lock a stream out of the map - after `patience` queries in a row in which it
// alone kept a real, path-sure head under twice the threshold it learns the fit anew.
TEST(FitChart, DecideCapsLearnsAndForgetsAChangedFitAfterItsPatience) {
  const Background bg{1.0, 2.0};  // z = (raw - 1) / 2
  const float t = 5.0f;
  const std::size_t patience = 10;
  FitChart chart;
  for (int k = 0; k < FitChart::kMinSamples; ++k)
    EXPECT_TRUE(std::isinf(chart.decide(INFINITY, -9.0f, bg, true, t, patience)));
  EXPECT_EQ(chart.samples(), FitChart::kMinSamples);
  // A hidden answer or a path margin under 2T teaches nothing.
  chart.decide(INFINITY, -9.0f, bg, false, t, patience);
  chart.decide(7.0f, -9.0f, bg, true, t, patience);
  EXPECT_EQ(chart.samples(), FitChart::kMinSamples);
  // A path margin lower than the chart's is kept.
  EXPECT_FLOAT_EQ(chart.decide(3.0f, -9.0f, bg, true, t, patience), 3.0f);
  // The fit worsens to z = -1 and stays there: capped (under the threshold once the average
  // has moved) for `patience` queries, then forgotten: the path margin again, and learning.
  float first = 0, last = 0;
  for (std::size_t k = 0; k <= patience; ++k) {
    last = chart.decide(INFINITY, -1.0f, bg, true, t, patience);
    if (k == 0) first = last;
    EXPECT_LT(last, 2 * t) << k;
  }
  EXPECT_LT(last, t);
  EXPECT_LT(last, first);
  EXPECT_EQ(chart.samples(), 0);  // forgotten
  EXPECT_TRUE(std::isinf(chart.decide(INFINITY, -1.0f, bg, true, t, patience)));
  EXPECT_EQ(chart.samples(), 1);
  // While the path margin itself is low (off the map), the chart's doubt is not counted:
  // it keeps what it learned however long that lasts.
  FitChart off;
  for (int k = 0; k < FitChart::kMinSamples; ++k) off.decide(INFINITY, -9.0f, bg, true, t, patience);
  for (std::size_t k = 0; k < 3 * patience; ++k) off.decide(2.0f, -1.0f, bg, true, t, patience);
  EXPECT_EQ(off.samples(), FitChart::kMinSamples);
  EXPECT_LT(off.decide(INFINITY, -1.0f, bg, true, t, patience), t);
  // Nor while the answer is hidden by its node cost.
  for (std::size_t k = 0; k < 3 * patience; ++k) off.decide(INFINITY, -1.0f, bg, false, t, patience);
  EXPECT_EQ(off.samples(), FitChart::kMinSamples);
}

// finish() ends a stream and forgets it: the next stream's answers do not depend on what the
// stream before it was - the gate's averages (node costs, background z) and their warm-up
// included. (Local contrast, so that no spread is estimated from the streams.)
TEST(GraphSearch, FinishForgetsTheStreamForTheNextOne) {
  PlainLayout layout({400});
  SearchConfig cfg = speed_config();
  cfg.normalisation = CostNormalisation::LocalContrast;
  cfg.relocalization_interval = 2;
  cfg.off_map_margin = 5.0f;
  cfg.relocalization_confidence = 0.9f;
  // Before: a stream of strong matches, or one of background only (off the map).
  TableCosts a(160, {400}, 98), b(160, {400}, 99);
  for (std::uint32_t q = 0; q < 160; ++q) a.plant(q, 0, 200 + q, 0.05f, 0.3f);
  LazySearch after_a(layout, cfg), after_b(layout, cfg);
  test::run_lazy(a, after_a, layout);
  test::run_lazy(b, after_b, layout);
  after_a.finish();
  after_b.finish();
  // Then the same stream of weaker matches for both.
  auto weaker = [] {
    TableCosts c(160, {400}, 97);
    for (std::uint32_t q = 0; q < 160; ++q) c.plant(q, 0, 20 + q, 0.4f, 0.5f);
    return c;
  };
  TableCosts c1 = weaker(), c2 = weaker();
  const auto x = test::run_lazy(c1, after_a, layout);
  const auto y = test::run_lazy(c2, after_b, layout);
  ASSERT_EQ(x.size(), y.size());
  std::size_t differ = 0;
  for (std::size_t q = 0; q < x.size(); ++q)
    differ += x[q].match != y[q].match || x[q].real != y[q].real ||
              x[q].used_candidates != y[q].used_candidates || x[q].confidence != y[q].confidence;
  EXPECT_EQ(differ, 0u);
}

// A path at speed 1 for 60 queries, then (a jump) at speed 3/2 from frame 250; every query
// has strong single-frame decoys that the candidate scan ranks first. A candidate traced
// back over the queries before it carries its sequence's evidence at its speed: the jump is
// followed at once, where untraced candidates need queries of their own to overtake.
// Six decoys a query (stronger than the path's matches), a path from frame 10 at speed 1,
// and at query 60 a jump to frame 250 at speed 3/2.
TableCosts decoys_and_jump_world() {
  TableCosts costs(140, {400}, 41);
  plant_decoys(costs, 9, 6);
  for (std::uint32_t q = 0; q < 60; ++q) costs.plant(q, 0, 10 + q, 0.3f, 0.45f);
  for (std::uint32_t q = 60; q < 140; ++q) costs.plant(q, 0, 250 + (3 * (q - 60)) / 2, 0.3f, 0.45f);
  return costs;
}

TEST(GraphSearch, TracedCandidatesFollowAJumpAtAnotherSpeedSooner) {
  auto first_right_after_jump = [](const std::vector<QueryAnswer>& a) {
    for (std::uint32_t q = 60; q < a.size(); ++q) {
      bool run = true;  // right from q on for 10 queries
      for (std::uint32_t k = q; k < std::min<std::uint32_t>(q + 10, a.size()) && run; ++k)
        run = a[k].real && std::abs(static_cast<long>(a[k].match.frame) -
                                    static_cast<long>(250 + (3 * (k - 60)) / 2)) <= 1;
      if (run) return q - 60;
    }
    return 1000u;
  };
  PlainLayout layout({400});
  SearchConfig cfg = speed_config();
  cfg.relocalization_interval = 2;
  cfg.relocalization_trace = 32;
  TableCosts a = decoys_and_jump_world(), b = decoys_and_jump_world();
  LazySearch traced(layout, cfg), plain(layout, cfg);
  const auto with = test::run_lazy(a, traced, layout, nullptr, true);
  const auto without = test::run_lazy(b, plain, layout, nullptr, false);
  const std::uint32_t t_with = first_right_after_jump(with);
  const std::uint32_t t_without = first_right_after_jump(without);
  std::printf("queries to follow the jump: traced %u, untraced %u\n", t_with, t_without);
  // Before the jump the path is followed once it is found (the decoys, stronger than the
  // path's matches, hold the first ~20 queries).
  std::size_t right_before = 0;
  for (std::uint32_t q = 30; q < 60; ++q)
    right_before += with[q].real && std::abs(static_cast<long>(with[q].match.frame) -
                                             static_cast<long>(10 + q)) <= 1;
  EXPECT_EQ(right_before, 30u);
  EXPECT_LE(t_with, 6u);  // measured 3 (untraced 8)
  EXPECT_LT(t_with, t_without);
}

// The gate asks the index when the best path's node costs rise a sigma over their long
// average - for two queries in a row: one poor query on a strong track (its frame's cost
// background-level, as a head one frame out of step on a map of unrelated frames) is no
// reason, three in a row are.
TEST(GraphSearch, TheGateIgnoresOnePoorQueryButNotABreak) {
  auto asks_after = [](std::uint32_t poor, bool left_out = false) {
    TableCosts costs(200, {300}, 47);
    // Strong matches (contrast about -3), poor queries near the background's worst (about
    // +1.3, still under m: real, not hidden).
    for (std::uint32_t q = 0; q < 200; ++q)
      costs.plant(q, 0, 10 + q, q < 121 || q >= 121 + poor ? 0.1f : 0.95f, 1.0f);
    PlainLayout layout({300});
    SearchConfig cfg = far_ahead_config();
    cfg.relocalization_confidence = 0.9f;
    // Without the off-map decision: on this clean world the fit chart answers "no match"
    // for a few queries after one poor query (the gate then asks for that reason).
    cfg.off_map_margin = 0.0f;
    cfg.contrast_leave_one_out = left_out;
    LazySearch search(layout, cfg);
    const auto answers = test::run_lazy(costs, search, layout, nullptr, true);
    std::size_t asked = 0, right = 0;
    for (std::size_t q = 121; q < 131; ++q) asked += answers[q].used_candidates;
    for (std::size_t q = 140; q < 200; ++q) right += answers[q].real && answers[q].match.frame == 10 + q;
    EXPECT_EQ(right, 60u) << poor << " poor queries";
    return asked;
  };
  EXPECT_EQ(asks_after(1), 0u);
  EXPECT_GE(asks_after(3), 1u);
  // With the frame left out of its window the matches score about -8, not -3: one poor
  // query lifts the short average by 2.4, past a sigma; the rise limit is a quarter of
  // (m - the long average), so it is still ignored (with a limit of one sigma: asked).
  EXPECT_EQ(asks_after(1, true), 0u);
  EXPECT_GE(asks_after(3, true), 1u);
}

// With the off-map decision on a clean world: the fit chart caps the margin only while
// this query's own fit, not only the recent average, lies beyond its limit. One poor query
// is then "no match" itself at most; the queries after it, back on the map's fit, are
// right (before: the 4 after it "no match", the first 3 with confidence 1).
TEST(GraphSearch, TheFitChartForgivesOnePoorQuery) {
  TableCosts costs(200, {300}, 47);
  for (std::uint32_t q = 0; q < 200; ++q) costs.plant(q, 0, 10 + q, q == 121 ? 0.95f : 0.1f, 1.0f);
  PlainLayout layout({300});
  SearchConfig cfg = far_ahead_config();
  cfg.relocalization_confidence = 0.9f;
  ASSERT_GT(cfg.off_map_margin, 0.0f);
  LazySearch search(layout, cfg);
  const auto answers = test::run_lazy(costs, search, layout, nullptr, true);
  std::size_t right_after = 0, right_before = 0;
  for (std::size_t q = 100; q < 121; ++q)
    right_before += answers[q].real && answers[q].match.frame == 10 + q;
  for (std::size_t q = 122; q < 200; ++q)
    right_after += answers[q].real && answers[q].match.frame == 10 + q;
  EXPECT_EQ(right_before, 21u);
  EXPECT_EQ(right_after, 78u);  // of 78
}

// The trace stops where no deeper junction can win (LazySearch::backfill's bound): every
// answer is the full trace's, bit for bit, at fewer cost evaluations - on a world of decoys
// and a jump at another speed (candidates traced at every speed), and on one that leaves the
// map and comes back.
TEST(GraphSearch, TheTraceBoundGivesTheFullTracesAnswersAtFewerCosts) {
  struct World {
    TableCosts costs;
    std::uint32_t frames;
    SearchConfig cfg;
  };
  SearchConfig jump_cfg = speed_config();
  jump_cfg.relocalization_interval = 2;
  jump_cfg.relocalization_trace = 32;
  jump_cfg.normalisation = CostNormalisation::LocalContrast;  // the bound is for local contrast
  jump_cfg.normalisation_window = 16;
  SearchConfig off_cfg = far_ahead_config();
  off_cfg.relocalization_confidence = 0.9f;
  // The contrast with the frame left out, and its clamp: the decoys (0.1 against 0.6 - 1)
  // reach it.
  SearchConfig jump_loo = jump_cfg, off_loo = off_cfg;
  jump_loo.contrast_leave_one_out = off_loo.contrast_leave_one_out = true;
  for (World w : {World{decoys_and_jump_world(), 400, jump_cfg}, World{far_ahead_world(), 300, off_cfg},
                  World{decoys_and_jump_world(), 400, jump_loo}, World{far_ahead_world(), 300, off_loo}}) {
    ASSERT_EQ(w.cfg.normalisation, CostNormalisation::LocalContrast);
    PlainLayout layout({w.frames});
    TableCosts other = w.costs;
    LazySearch bounded(layout, w.cfg), full(layout, w.cfg);
    full.set_trace_bound(false);
    const auto a = test::run_lazy(w.costs, bounded, layout, nullptr, true);
    const auto b = test::run_lazy(other, full, layout, nullptr, true);
    ASSERT_EQ(a.size(), b.size());
    std::size_t evals_a = 0, evals_b = 0, asked = 0;
    for (std::size_t q = 0; q < a.size(); ++q) {
      SCOPED_TRACE("query " + std::to_string(q));
      EXPECT_EQ(a[q].match, b[q].match);
      EXPECT_EQ(a[q].real, b[q].real);
      EXPECT_EQ(to_string(a[q].speed), to_string(b[q].speed));
      EXPECT_EQ(a[q].accumulated, b[q].accumulated);
      EXPECT_EQ(a[q].margin, b[q].margin);
      EXPECT_EQ(a[q].confidence, b[q].confidence);
      EXPECT_EQ(a[q].nodes, b[q].nodes);
      evals_a += a[q].evaluations;
      evals_b += b[q].evaluations;
      asked += a[q].used_candidates;
    }
    ASSERT_GT(asked, 10u);
    std::printf("cost evaluations: bounded %zu, full trace %zu\n", evals_a, evals_b);
    EXPECT_LT(evals_a, evals_b);
  }
}

// The histories of past queries the Localizer keeps: the newest `capacity` queries, age 1 =
// the one before the newest.
TEST(GraphSearch, QueryHistoriesHoldThePastQueries) {
  DescriptorMatrix ref = DescriptorMatrix::binary(4, 64);
  for (std::size_t r = 0; r < 4; ++r) ref.mutable_code(r)[0] = (1ull << (8 * r)) - 1;
  DescriptorCosts costs({&ref});
  DescriptorHistory h(costs, 3);
  DescriptorMatrix q = DescriptorMatrix::binary(5, 64);
  for (std::size_t r = 0; r < 5; ++r) q.mutable_code(r)[0] = (1ull << (4 * r)) - 1;
  EXPECT_EQ(h.depth(), 0u);
  EXPECT_THROW(h.past(1), Error);
  for (std::size_t r = 0; r < 5; ++r) {
    h.push(q, r);
    EXPECT_EQ(h.depth(), std::min<std::size_t>(r, 2));
    for (std::size_t age = 1; age <= h.depth(); ++age) {
      DescriptorCosts expect({&ref});
      expect.set_query(q, r - age);
      for (std::uint32_t j = 0; j < 4; ++j) EXPECT_EQ(h.past(age).cost(0, j), expect.cost(0, j));
    }
  }
  EXPECT_THROW(h.past(3), Error);
  h.clear();
  EXPECT_EQ(h.depth(), 0u);

  std::vector<float> v(6 * 3);
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = static_cast<float>(k);
  MatrixCosts m(6, 3, v, MatrixCosts::Values::Cost);
  MatrixHistory mh(m, 2);
  mh.set_row(0);
  EXPECT_EQ(mh.depth(), 0u);
  mh.set_row(4);
  EXPECT_EQ(mh.depth(), 2u);
  float out[3];
  mh.past(2).costs(0, 0, 3, out);
  EXPECT_EQ(out[0], 6.0f);  // row 2
  EXPECT_EQ(mh.past(1).cost(0, 2), 11.0f);
  mh.restart();  // a new stream from row 5
  mh.set_row(5);
  EXPECT_EQ(mh.depth(), 0u);
  EXPECT_THROW(mh.set_row(6), Error);
}

// A float map's history remembers each past (sequence, frame) cost (RememberedCosts): the
// same numbers as costing afresh, overlapping and repeated ranges computed once, and a slot
// that takes a new query forgets the old one's costs.
TEST(GraphSearch, FloatHistoriesRememberTheirCostsAndForgetThemOnANewQuery) {
  std::mt19937 rng(3);
  std::normal_distribution<float> n01(0.0f, 1.0f);
  DescriptorMatrix ref = DescriptorMatrix::floats(40, 8), ref2 = DescriptorMatrix::floats(40, 8);
  DescriptorMatrix q = DescriptorMatrix::floats(6, 8);
  for (std::size_t r = 0; r < 40; ++r)
    for (std::size_t d = 0; d < 8; ++d) {
      ref.mutable_vec(r)[d] = n01(rng);
      ref2.mutable_vec(r)[d] = n01(rng);
    }
  for (std::size_t r = 0; r < 6; ++r)
    for (std::size_t d = 0; d < 8; ++d) q.mutable_vec(r)[d] = n01(rng);
  DescriptorCosts costs({&ref, &ref2}, FloatMetric::L2);
  DescriptorHistory h(costs, 3);
  for (std::size_t r = 0; r < 6; ++r) {
    if (r == 3) h.clear();  // a new stream: only queries pushed since count
    h.push(q, r);
    for (std::size_t age = 1; age <= h.depth(); ++age) {
      DescriptorCosts expect({&ref, &ref2}, FloatMetric::L2);
      expect.set_query(q, r - age);
      const QueryCosts& past = h.past(age);
      std::vector<float> a(12), b(12), c(20), d(5), e(12);
      past.costs(0, 5, 12, a.data());       // frames 5-16
      past.costs(0, 10, 12, b.data());      // 10-21: 7 of them remembered, 5 new
      const float one = past.cost(0, 30);   // one more
      past.costs(0, 0, 20, c.data());       // 0-19: 5 new
      past.costs(0, 28, 5, d.data());       // 28-32: 30 remembered amid 4 new
      past.costs(1, 5, 12, e.data());       // the other sequence: 12 new
      for (std::uint32_t j = 0; j < 12; ++j) {
        EXPECT_EQ(a[j], expect.cost(0, 5 + j));
        EXPECT_EQ(b[j], expect.cost(0, 10 + j));
      }
      for (std::uint32_t j = 0; j < 20; ++j) EXPECT_EQ(c[j], expect.cost(0, j));
      for (std::uint32_t j = 0; j < 5; ++j) EXPECT_EQ(d[j], expect.cost(0, 28 + j));
      for (std::uint32_t j = 0; j < 12; ++j) EXPECT_EQ(e[j], expect.cost(1, 5 + j));
      EXPECT_EQ(one, expect.cost(0, 30));
      const auto* remembered = dynamic_cast<const RememberedCosts*>(&past);
      ASSERT_NE(remembered, nullptr);
      // Asked again at every later query while in the history: computed once.
      EXPECT_EQ(remembered->computed(), 12u + 5u + 1u + 5u + 4u + 12u)
          << "query " << r << ", age " << age;
    }
  }
  // Binary maps are costed afresh (a Hamming cost is cheaper than the lookup).
  DescriptorMatrix bref = DescriptorMatrix::binary(4, 64), bq = DescriptorMatrix::binary(2, 64);
  DescriptorCosts bcosts({&bref});
  DescriptorHistory bh(bcosts, 2);
  bh.push(bq, 0);
  bh.push(bq, 1);
  EXPECT_EQ(dynamic_cast<const RememberedCosts*>(&bh.past(1)), nullptr);
}

TEST(GraphSearch, SpeedsParseAndValidate) {
  EXPECT_EQ(to_string(parse_speed("1/4")), "1/4");
  EXPECT_EQ(to_string(parse_speed("0.5")), "1/2");
  EXPECT_EQ(to_string(parse_speed("1.5")), "3/2");
  EXPECT_EQ(to_string(parse_speed("2")), "2");
  EXPECT_EQ(to_string(parse_speed("4/2")), "2");
  for (const char* bad : {"0", "-1", "abc", "1/0", "0.123456", "1/13", "nan", "1/2x"})
    EXPECT_THROW(parse_speed(bad), Error) << bad;
  SearchConfig cfg;
  cfg.speeds = {Speed{1, 2}, Speed{2, 1}};
  EXPECT_THROW(cfg.validate(), Error);  // no speed 1
  cfg.speeds = {Speed{2, 1}, Speed{1, 1}};
  EXPECT_THROW(cfg.validate(), Error);  // not ascending
  cfg.speeds = default_speeds();
  EXPECT_NO_THROW(cfg.validate());
}

TEST(GraphSearch, FinalPathRevisesEarlierAnswers) {
  // Query 20 alone looks best at a decoy far away; the path through it is expensive, so
  // the final path keeps the true frame there even though the online answer may differ.
  TableCosts costs(60, {400}, 8);
  for (std::uint32_t q = 0; q < 60; ++q) costs.plant(q, 0, 100 + q, 0.15f);
  costs.plant(20, 0, 300, 0.0f, 0.6f);
  PlainLayout layout({400});
  SearchConfig cfg = test::raw_config();
  LazySearch search(layout, cfg);
  std::vector<PathEntry> path;
  test::run_lazy(costs, search, layout, &path);
  ASSERT_EQ(path.size(), 60u);
  for (std::uint32_t q = 0; q < 60; ++q) EXPECT_EQ(path[q].match.frame, 100 + q) << q;
}

TEST(GraphSearch, MemoryStaysBoundedOnALongStream) {
  // 20000 queries over a 500-frame loop driven again and again: rows are committed as
  // they become final, so the live rows and nodes stay small however long it runs.
  const std::uint32_t len = 500;
  PlainLayout layout({len});
  SearchConfig cfg = test::raw_config();
  LazySearch search(layout, cfg);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> u(0.6f, 1.0f);
  class LoopCosts : public QueryCosts {
   public:
    std::uint32_t truth = 0;
    std::mt19937_64* rng = nullptr;
    float cost(std::uint32_t, std::uint32_t j) const override {
      const std::uint32_t d = j > truth ? j - truth : truth - j;
      if (d == 0) return 0.1f;
      if (d == 1) return 0.4f;
      return 0.6f + 0.4f * static_cast<float>((j * 2654435761u + truth * 40503u) % 1000) / 1000.f;
    }
  } costs;
  std::size_t committed = 0, max_rows = 0, max_nodes = 0, correct = 0;
  std::size_t next_expected = 0;
  for (std::size_t q = 0; q < 20000; ++q) {
    costs.truth = static_cast<std::uint32_t>(q % len);
    std::vector<FrameRef> cands;
    if (search.needs_candidates()) cands = exhaustive_candidates(costs, layout, 10);
    const QueryAnswer a = search.step(costs, cands);
    correct += a.real && a.match.frame == costs.truth;
    for (const PathEntry& e : search.take_committed()) {
      ASSERT_EQ(e.query, next_expected++);  // every query once, in order
      ++committed;
    }
    max_rows = std::max(max_rows, search.live_rows());
    max_nodes = std::max(max_nodes, search.live_nodes());
  }
  const auto tail = search.finish();
  for (const PathEntry& e : tail) ASSERT_EQ(e.query, next_expected++);
  EXPECT_EQ(next_expected, 20000u);
  EXPECT_LT(max_rows, 50u);
  EXPECT_LT(max_nodes, 500u);
  EXPECT_GT(committed, 19900u);
  // Each wrap from frame 499 to 0 costs a few queries of relocalization; all else right.
  EXPECT_GT(correct, 20000u * 9 / 10);
}

TEST(GraphSearch, BadInputIsAnError) {
  PlainLayout layout({10});
  SearchConfig bad = test::raw_config();
  bad.expansion_rate = 0;
  EXPECT_THROW(LazySearch(layout, bad), Error);
  bad = test::raw_config();
  bad.step_min = 3;
  bad.step_max = 1;
  EXPECT_THROW(LazySearch(layout, bad), Error);
  LazySearch search(layout, test::raw_config());
  TableCosts costs(1, {10}, 1);
  EXPECT_THROW(search.step(costs, {FrameRef{0, 10}}), Error);
  EXPECT_THROW(search.step(costs, {FrameRef{1, 0}}), Error);
  // No candidates for the first query: no answer yet, and it asks again.
  const QueryAnswer a = search.step(costs, {});
  EXPECT_FALSE(a.has_node);
  EXPECT_TRUE(search.needs_candidates());
  class NanCosts : public QueryCosts {
    float cost(std::uint32_t, std::uint32_t) const override { return NAN; }
  } nan_costs;
  EXPECT_THROW(search.step(nan_costs, {FrameRef{0, 1}}), Error);
}

}  // namespace
}  // namespace seqloc

