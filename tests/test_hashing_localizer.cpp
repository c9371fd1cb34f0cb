// The Localizer relocalizing through the LSH candidate index: a query stream that leaves
// the map for a detour of random frames and comes back further along, and one that starts
// at a random place of a long multi-sequence map. Maps of random 256-bit codes built in
// memory; queries are map frames with about 1/16 of the bits flipped.
#include <gtest/gtest.h>

#include <random>

#include "engine/localizer.hpp"

namespace seqloc {
namespace {

constexpr const char* kLsh = "lsh:tables=6,key=12,probe=1";

DescriptorMatrix random_codes(std::size_t rows, std::mt19937_64& rng) {
  DescriptorMatrix m = DescriptorMatrix::binary(rows, 256);
  for (std::size_t r = 0; r < rows; ++r)
    for (int w = 0; w < 4; ++w) m.mutable_code(r)[w] = rng();
  return m;
}

Map make_map(std::size_t sequences, std::size_t length, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Map map(Describer(DescriptorConfig{}).spec());
  for (std::size_t t = 0; t < sequences; ++t) {
    SequenceParts parts;
    parts.name = "drive" + std::to_string(t);
    parts.descriptors = random_codes(length, rng);
    map.add_sequence(Sequence(std::move(parts)));
  }
  return map;
}

// Candidates only when lost; with local-contrast costs a random frame costs about 0 and a
// true match about -3, so m = -1 hides off-map frames (as in `seqloc bench graph`).
LocalizerConfig lsh_config() {
  LocalizerConfig c;
  c.candidate_index = kLsh;
  c.search.relocalization_interval = 0;
  c.search.non_match_cost = -1.0f;
  // A true match costs about -3 here against -1 for a hidden node: 2 sigma gained per
  // query. At the default relocalization cost of 12 sigma a candidate needs 6 queries to
  // pay it back, and after a detour the bundle of hidden paths fills max_nodes and crowds
  // it out first (seen with the exact index too); 3 sigma lets it through in 2.
  c.search.relocalization_cost = 3.0f;
  return c;
}

void set_query(DescriptorMatrix& q, std::size_t row, const std::uint64_t* code,
               std::mt19937_64& rng) {
  for (int w = 0; w < 4; ++w) q.mutable_code(row)[w] = code[w] ^ (rng() & rng() & rng() & rng());
}

TEST(HashingLocalizer, ADetourOffTheMapRelocalizesThroughTheLshIndex) {
  const Map map = make_map(2, 20'000, 1);
  std::mt19937_64 rng(2);
  // 150 queries along drive 1 from frame 4000, 50 random frames, then drive 1 again from
  // frame 9000 (the detour came back elsewhere).
  constexpr std::size_t kBefore = 150, kDetour = 50, kAfter = 150;
  DescriptorMatrix q = DescriptorMatrix::binary(kBefore + kDetour + kAfter, 256);
  std::vector<long> truth;
  const DescriptorMatrix& drive = map.sequence(1).descriptors();
  for (std::size_t i = 0; i < kBefore; ++i)
    set_query(q, i, drive.code(4000 + i), rng), truth.push_back(4000 + i);
  for (std::size_t i = 0; i < kDetour; ++i) {
    for (int w = 0; w < 4; ++w) q.mutable_code(kBefore + i)[w] = rng();
    truth.push_back(-1);
  }
  for (std::size_t i = 0; i < kAfter; ++i)
    set_query(q, kBefore + kDetour + i, drive.code(9000 + i), rng), truth.push_back(9000 + i);

  Localizer loc(map, lsh_config());
  std::size_t right_before = 0, hidden_detour = 0, right_after = 0, evaluations = 0;
  for (std::size_t i = 0; i < q.rows(); ++i) {
    const LocalizeResult r = loc.localize(q, i);
    evaluations += r.evaluations;
    const bool right =
        r.matched && r.match.sequence == 1 && std::labs(long(r.match.frame) - truth[i]) <= 2;
    if (i >= 10 && i < kBefore) right_before += right;
    if (i >= kBefore + 10 && i < kBefore + kDetour) hidden_detour += !r.matched;
    if (i >= kBefore + kDetour + 15) right_after += right;
  }
  EXPECT_GE(right_before, kBefore - 10 - 2);
  // Random frames have local-contrast costs ~N(0, 1): the best of a few hundred costed
  // frames is often under m, so some detour queries get a (wrong) real match.
  EXPECT_GE(hidden_detour, (kDetour - 10) / 2);
  EXPECT_GE(right_after, kAfter - 15 - 2) << "did not relocalize after the detour";
  // Candidates came from the hashed tables, not a scan of all 40k frames per lost query.
  EXPECT_LT(evaluations / q.rows(), 20'000u);
}

TEST(HashingLocalizer, AQueryStartingAtARandomPlaceOfALongMultiSequenceMapIsFound) {
  const Map map = make_map(5, 40'000, 3);  // 200k frames
  std::mt19937_64 rng(4);
  const std::uint32_t t = static_cast<std::uint32_t>(rng() % 5);
  const std::size_t start = 1000 + rng() % 30'000;
  const DescriptorMatrix& drive = map.sequence(t).descriptors();
  DescriptorMatrix q = DescriptorMatrix::binary(100, 256);
  for (std::size_t i = 0; i < q.rows(); ++i) set_query(q, i, drive.code(start + i), rng);
  Localizer loc(map, lsh_config());
  std::size_t right = 0;
  for (std::size_t i = 0; i < q.rows(); ++i) {
    const LocalizeResult r = loc.localize(q, i);
    if (i >= 5)
      right += r.matched && r.match.sequence == t &&
               std::labs(long(r.match.frame) - long(start + i)) <= 2;
  }
  EXPECT_GE(right, 95u - 2) << "sequence " << t << " from frame " << start;
}

}  // namespace
}  // namespace seqloc
