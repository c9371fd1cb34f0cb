// The two synthetic similarity matrices of the localizer issue, generated here (seeded):
// 2000 queries x 10,000 references, background N(0.3, 0.05), the true cell N(0.8, 0.03)
// and its two neighbours N(0.55, 0.05); a path from reference 500 whose speed is drawn
// from U(0.8, 1.2) and held for 20-100 queries. In the second, queries 800-999 are off
// the map and the path resumes at reference 6000. Both must be answered correctly online,
// query by query: within two frames on the map, "no match" off it; the second recovering
// within three queries of coming back.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "graph/cost_sources.hpp"
#include "graph/lazy_search.hpp"

namespace seqloc {
namespace {

constexpr std::uint32_t kRefs = 10000;
constexpr std::size_t kQueries = 2000;

// Every cell drawn on demand from a counter-based generator: the same matrix as a stored
// one (deterministic per cell), without 80 MB of memory.
class SyntheticSimilarity : public QueryCosts {
 public:
  SyntheticSimilarity(std::uint64_t seed, bool detour) : seed_(seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> speed(0.8, 1.2);
    std::uniform_int_distribution<int> hold(20, 100);
    double pos = 500;
    double v = speed(rng);
    int left = hold(rng);
    truth_.resize(kQueries);
    for (std::size_t q = 0; q < kQueries; ++q) {
      if (detour && q == 1000) pos = 6000;
      const bool off = detour && q >= 800 && q < 1000;
      truth_[q] = off ? -1 : static_cast<std::int64_t>(std::lround(pos));
      if (--left == 0) {
        v = speed(rng);
        left = hold(rng);
      }
      pos += v;
    }
  }
  void set_query(std::size_t q) { q_ = q; }
  std::int64_t truth(std::size_t q) const { return truth_[q]; }
  // Cost = 1 - similarity.
  float cost(std::uint32_t, std::uint32_t j) const override {
    const std::int64_t t = truth_[q_];
    const double z = normal(q_, j);
    double s;
    if (t >= 0 && j == t)
      s = 0.8 + 0.03 * z;
    else if (t >= 0 && (j + 1 == t || j == t + 1))
      s = 0.55 + 0.05 * z;
    else
      s = 0.3 + 0.05 * z;
    return static_cast<float>(1.0 - s);
  }

 private:
  static std::uint64_t mix(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
  }
  double normal(std::size_t q, std::uint32_t j) const {
    const std::uint64_t h = mix(seed_ ^ mix(q * 0x100000001b3ull + j));
    const double u1 = (static_cast<double>(h >> 11) + 0.5) / 9007199254740992.0;
    const double u2 = (static_cast<double>(mix(h) >> 11) + 0.5) / 9007199254740992.0;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  std::uint64_t seed_;
  std::vector<std::int64_t> truth_;
  std::size_t q_ = 0;
};

SearchConfig synthetic_config() {
  SearchConfig c;
  c.normalisation = CostNormalisation::None;
  c.sigma = 0.05f;  // the background spread
  c.non_match_cost = 0.35f;
  c.step_min = 0;
  c.step_max = 2;
  c.transition_penalty = 1.0f;
  c.expansion_rate = 0.25f;
  c.max_nodes = 256;
  c.hypothesis_radius = 0;
  c.relocalization_candidates = 10;
  c.relocalization_cost = 2.0f;
  c.relocalization_interval = 0;
  return c;
}

struct Outcome {
  std::size_t wrong_on_map = 0, real_off_map = 0, first_correct_after_detour = 0;
  double mean_evaluations = 0;
};

Outcome run(SyntheticSimilarity& world) {
  PlainLayout layout({kRefs});
  LazySearch search(layout, synthetic_config());
  Outcome o;
  bool back = false;
  for (std::size_t q = 0; q < kQueries; ++q) {
    world.set_query(q);
    std::vector<FrameRef> cands;
    if (search.needs_candidates())
      cands = exhaustive_candidates(world, layout, search.config().relocalization_candidates);
    const QueryAnswer a = search.step(world, cands);
    o.mean_evaluations += static_cast<double>(a.evaluations);
    const std::int64_t t = world.truth(q);
    if (t < 0) {
      o.real_off_map += a.real;
      continue;
    }
    const bool ok = a.real && std::llabs(static_cast<std::int64_t>(a.match.frame) - t) <= 2;
    if (q >= 1000 && !back && ok) {
      back = true;
      o.first_correct_after_detour = q;
    }
    if (!ok && !(q >= 1000 && q < 1003)) {
      ++o.wrong_on_map;
      ADD_FAILURE() << "query " << q << ": answered " << (a.real ? "" : "hidden ") << a.match.frame
                    << ", truth " << t;
    }
  }
  o.mean_evaluations /= kQueries;
  return o;
}

TEST(GraphSynthetic, PathFromReference500IsAnsweredOnlineEveryQuery) {
  SyntheticSimilarity world(2024, false);
  ASSERT_EQ(world.truth(0), 500);
  const Outcome o = run(world);
  EXPECT_EQ(o.wrong_on_map, 0u);
  EXPECT_LT(o.mean_evaluations, 50.0);
  std::printf("mean cost evaluations per query: %.1f\n", o.mean_evaluations);
}

TEST(GraphSynthetic, DetourOffTheMapThenResumeAt6000) {
  SyntheticSimilarity world(77, true);
  ASSERT_EQ(world.truth(1000), 6000);
  ASSERT_EQ(world.truth(900), -1);
  const Outcome o = run(world);
  EXPECT_EQ(o.wrong_on_map, 0u);
  EXPECT_EQ(o.real_off_map, 0u) << "off-map queries must be answered 'no match'";
  EXPECT_GE(o.first_correct_after_detour, 1000u);
  EXPECT_LE(o.first_correct_after_detour, 1002u) << "recovered later than three queries";
}

}  // namespace
}  // namespace seqloc
