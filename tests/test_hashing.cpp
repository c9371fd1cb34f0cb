// The hashed candidate indices against the exact scan: the factory string, exact answers
// on small maps, recall on a larger random map with planted near neighbours, edge cases,
// and reproducibility of two separately built indices.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "hashing/candidate_index.hpp"
#include "hashing/lsh_index.hpp"
#include "hashing_test_util.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

using test::random_codes;

// Queries that are map rows (of `seq`, chosen at random) with `flips` distinct bits
// flipped: each has a true near neighbour.
struct Planted {
  DescriptorMatrix queries;
  std::vector<std::size_t> rows;
};
Planted planted(const DescriptorMatrix& seq, std::size_t n, std::size_t flips, std::uint64_t seed) {
  Planted p;
  p.queries = DescriptorMatrix::binary(n, seq.dims());
  std::mt19937_64 rng(seed);
  for (std::size_t q = 0; q < n; ++q) {
    const std::size_t r = rng() % seq.rows();
    p.rows.push_back(r);
    for (std::size_t b = 0; b < seq.dims(); ++b) p.queries.set_bit(q, b, seq.bit(r, b));
    std::vector<std::size_t> bits(seq.dims());
    for (std::size_t b = 0; b < bits.size(); ++b) bits[b] = b;
    std::shuffle(bits.begin(), bits.end(), rng);
    for (std::size_t f = 0; f < flips; ++f) p.queries.set_bit(q, bits[f], !seq.bit(r, bits[f]));
  }
  return p;
}

using test::expect_same;

TEST(IndexSpec, ErrorsNameTheStringAndTheProblem) {
  auto message = [](const std::string& spec) {
    try {
      make_candidate_index(spec, FloatMetric::L2);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto has = [](const std::string& msg, const std::string& needle) {
    return msg.find(needle) != std::string::npos;
  };
  EXPECT_TRUE(has(message("lsh:tables=x"), "'lsh:tables=x'"));
  EXPECT_TRUE(has(message("lsh:tables=x"), "whole number"));
  EXPECT_TRUE(has(message("lsh:depth=3"), "unknown parameter 'depth'"));
  EXPECT_TRUE(has(message("lsh:key=40"), "[1, 24]"));
  EXPECT_TRUE(has(message("lsh:key"), "key=value"));
  EXPECT_TRUE(has(message("lsh:key=8,key=9"), "twice"));
  EXPECT_TRUE(has(message("lsh:"), "no parameters"));
  EXPECT_TRUE(has(message("lsh:key=8,"), "empty parameter"));
  EXPECT_TRUE(has(message("magic"), "unknown index 'magic'"));
  EXPECT_TRUE(has(message("exact:k=1"), "unknown parameter 'k'"));
  EXPECT_NO_THROW(make_candidate_index("lsh", FloatMetric::L2));
  EXPECT_NO_THROW(
      make_candidate_index("lsh:tables=8,key=16,probe=2,seed=7,scan=0", FloatMetric::L2));
  EXPECT_EQ(make_candidate_index("lsh:key=16", FloatMetric::L2)->name(),
            "lsh:tables=6,key=16,probe=1,seed=1,scan=2000");
}

TEST(LshIndex, SmallMapsGiveTheExactAnswerIncludingTies) {
  // 40-bit codes, two sequences: many equal distances. Under `scan` frames the index scans.
  const DescriptorMatrix a = random_codes(300, 40, 1), b = random_codes(150, 40, 2);
  const DescriptorMatrix q = random_codes(20, 40, 3);
  ExactScanIndex exact;
  auto lsh = make_candidate_index("lsh:key=8", FloatMetric::L2);
  for (CandidateIndex* i : {static_cast<CandidateIndex*>(&exact), lsh.get()}) {
    i->add_sequence(a);
    i->add_sequence(b);
  }
  for (std::size_t k : {1u, 7u, 50u})
    for (std::size_t r = 0; r < q.rows(); ++r)
      expect_same(lsh->search(q, r, k), exact.search(q, r, k), "k " + std::to_string(k));
}

TEST(LshIndex, HashedSearchOnASmallMapFindsThePlantedNeighbourInExactOrder) {
  // scan=0: the tables answer even on 500 frames. Every candidate carries its exact
  // distance, in the interface's order, and the planted row (4 bits off) comes first.
  const DescriptorMatrix a = random_codes(500, 256, 4), b = random_codes(300, 256, 5);
  const Planted p = planted(b, 30, 4, 6);
  LshIndex lsh(LshParams{6, 10, 1, 1, 0});
  ExactScanIndex exact;
  lsh.add_sequence(a), lsh.add_sequence(b);
  exact.add_sequence(a), exact.add_sequence(b);
  for (std::size_t q = 0; q < p.rows.size(); ++q) {
    const auto got = lsh.search(p.queries, q, 5);
    ASSERT_EQ(got.size(), 5u);
    EXPECT_EQ(got[0].frame, (FrameRef{1, static_cast<std::uint32_t>(p.rows[q])}));
    expect_same({got[0]}, {exact.search(p.queries, q, 1)[0]}, "nearest");
    for (std::size_t i = 0; i < got.size(); ++i) {
      const DescriptorMatrix& s = got[i].frame.sequence == 0 ? a : b;
      EXPECT_EQ(got[i].distance, static_cast<float>(hamming_distance(
                                     p.queries.code(q), s.code(got[i].frame.frame), 4)));
      if (i > 0) {
        EXPECT_LE(got[i - 1].distance, got[i].distance);
        if (got[i - 1].distance == got[i].distance) {
          EXPECT_LT(got[i - 1].frame, got[i].frame);
        }
      }
    }
  }
}

TEST(LshIndex, RecallAtTenOnALargerRandomMapIsAboveTheBound) {
  // 40k random 256-bit codes in two sequences, 300 queries each a map row with 16 bits
  // flipped. Bound: the exact nearest neighbour is among the 10 candidates for >= 95% of
  // the queries (measured: 100%), at a fraction of the map's frames looked at.
  const DescriptorMatrix a = random_codes(25'000, 256, 7), b = random_codes(15'000, 256, 8);
  const Planted p = planted(a, 300, 16, 9);
  LshIndex lsh(LshParams{6, 12, 1, 1, 0});
  ExactScanIndex exact;
  lsh.add_sequence(a), lsh.add_sequence(b);
  exact.add_sequence(a), exact.add_sequence(b);
  std::size_t hit10 = 0, hit1 = 0, looked = 0;
  for (std::size_t q = 0; q < p.rows.size(); ++q) {
    const Candidate nearest = exact.search(p.queries, q, 1)[0];
    const auto got = lsh.search(p.queries, q, 10);
    looked += lsh.last_search_cost();
    hit1 += got[0].frame == nearest.frame;
    hit10 += std::any_of(got.begin(), got.end(),
                         [&](const Candidate& c) { return c.frame == nearest.frame; });
  }
  const double n = static_cast<double>(p.rows.size());
  EXPECT_GE(hit10 / n, 0.95);
  EXPECT_GE(hit1 / n, 0.95);
  EXPECT_LT(looked / n, 0.25 * 40'000);
}

TEST(LshIndex, EdgeCasesGiveClearAnswers) {
  const DescriptorMatrix q = random_codes(1, 256, 10);
  LshIndex empty(LshParams{});
  EXPECT_TRUE(empty.search(q, 0, 5).empty());
  EXPECT_EQ(empty.memory_bytes(), 0u);
  // k larger than the map, on the hashed path (scan=0): every frame, in exact order.
  const DescriptorMatrix a = random_codes(3, 256, 11);
  LshIndex tiny(LshParams{2, 8, 1, 1, 0});
  ExactScanIndex exact;
  tiny.add_sequence(a);
  exact.add_sequence(a);
  expect_same(tiny.search(q, 0, 10), exact.search(q, 0, 10), "k > map");
  EXPECT_TRUE(tiny.search(q, 0, 0).empty());
  // Wrong sizes and kinds.
  EXPECT_THROW(tiny.search(random_codes(1, 128, 12), 0, 3), Error);
  EXPECT_THROW(tiny.search(DescriptorMatrix::floats(1, 256), 0, 3), Error);
  EXPECT_THROW(tiny.add_sequence(random_codes(2, 64, 13)), Error);
  // Float maps are keyed by sign random projections (test_hashing_float.cpp); kinds do
  // not mix.
  LshIndex floats(LshParams{});
  floats.add_sequence(DescriptorMatrix::floats(4, 512));
  try {
    floats.add_sequence(random_codes(2, 256, 15));
    FAIL() << "a binary sequence in a float LSH index";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("float"), std::string::npos) << e.what();
  }
  LshIndex long_key(LshParams{1, 20, 1, 1, 0});
  EXPECT_THROW(long_key.add_sequence(random_codes(2, 16, 14)), Error);
}

TEST(LshIndex, SameMapAndConfigGiveTheSameCandidates) {
  const DescriptorMatrix a = random_codes(20'000, 256, 15);
  const Planted p = planted(a, 50, 40, 16);  // far queries: candidates depend on the tables
  const DescriptorMatrix noise = random_codes(50, 256, 17);
  auto one = make_candidate_index("lsh:tables=4,key=14,probe=1,seed=3,scan=0", FloatMetric::L2);
  auto two = make_candidate_index("lsh:tables=4,key=14,probe=1,seed=3,scan=0", FloatMetric::L2);
  auto other = make_candidate_index("lsh:tables=4,key=14,probe=1,seed=4,scan=0", FloatMetric::L2);
  one->add_sequence(a), two->add_sequence(a), other->add_sequence(a);
  std::size_t differs = 0;
  for (const DescriptorMatrix* qs : {&p.queries, &noise})
    for (std::size_t q = 0; q < qs->rows(); ++q) {
      const auto r1 = one->search(*qs, q, 10);
      expect_same(two->search(*qs, q, 10), r1, "second index");
      const auto r3 = other->search(*qs, q, 10);
      differs += r3.size() != r1.size() || !std::equal(r1.begin(), r1.end(), r3.begin(),
                                                       [](const Candidate& x, const Candidate& y) {
                                                         return x.frame == y.frame;
                                                       });
    }
  EXPECT_GT(differs, 0u) << "another seed should draw other tables";
}

TEST(LshIndex, AddingASequenceAfterSearchingRebuildsTheTables) {
  const DescriptorMatrix a = random_codes(5'000, 256, 18), b = random_codes(5'000, 256, 19);
  const Planted p = planted(b, 20, 8, 20);
  LshIndex lsh(LshParams{6, 12, 1, 1, 0});
  lsh.add_sequence(a);
  EXPECT_EQ(lsh.search(p.queries, 0, 1)[0].frame.sequence, 0u);
  lsh.add_sequence(b);
  EXPECT_EQ(lsh.size(), 10'000u);
  for (std::size_t q = 0; q < p.rows.size(); ++q)
    EXPECT_EQ(lsh.search(p.queries, q, 1)[0].frame,
              (FrameRef{1, static_cast<std::uint32_t>(p.rows[q])}));
  EXPECT_GT(lsh.memory_bytes(), 6u * 10'000u * 4u);
}

}  // namespace
}  // namespace seqloc
