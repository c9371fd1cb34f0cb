// The baselines of the evaluation harness against plain reference implementations on
// small random inputs: FI (bit-by-bit Hamming over every frame), ABLE-M (concatenated
// codes), SeqSLAM (written out loop by loop from its definition), and the graph and exact
// searches on a drive that revisits the map.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "eval/eval_baselines.hpp"
#include "features/sequence_distance.hpp"
#include "io/error.hpp"

namespace seqloc {
namespace {

constexpr std::size_t kBits = 256;

DescriptorMatrix random_codes(std::size_t rows, std::uint64_t seed) {
  DescriptorMatrix m = DescriptorMatrix::binary(rows, kBits);
  std::mt19937_64 rng(seed);
  for (std::size_t r = 0; r < rows; ++r)
    for (std::size_t b = 0; b < kBits; ++b) m.set_bit(r, b, rng() & 1u);
  return m;
}

// Query i = map frame offset + i of sequence 0 with `flips` random bits flipped.
DescriptorMatrix revisit(const DescriptorMatrix& ref, std::size_t offset, std::size_t n,
                         std::size_t flips, std::uint64_t seed) {
  DescriptorMatrix q = ref.copy_rows(offset, n);
  std::mt19937_64 rng(seed);
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t k = 0; k < flips; ++k) {
      const std::size_t b = rng() % kBits;
      q.set_bit(r, b, !q.bit(r, b));
    }
  return q;
}

Map make_map(std::vector<DescriptorMatrix> seqs) {
  DescriptorSpec spec;
  spec.kind = DescriptorKind::Binary;
  spec.dims = kBits;
  spec.method = "external";
  Map map(spec);
  for (std::size_t t = 0; t < seqs.size(); ++t) {
    SequenceParts p;
    p.name = "s" + std::to_string(t);
    p.descriptors = std::move(seqs[t]);
    map.add_sequence(Sequence(std::move(p)));
  }
  return map;
}

double plain_hamming(const DescriptorMatrix& a, std::size_t i, const DescriptorMatrix& b,
                     std::size_t j) {
  double d = 0;
  for (std::size_t k = 0; k < kBits; ++k) d += a.bit(i, k) != b.bit(j, k);
  return d;
}

TEST(EvalBaselines, FiIsTheBestOfEveryFrame) {
  std::vector<DescriptorMatrix> seqs;
  seqs.push_back(random_codes(30, 1));
  seqs.push_back(random_codes(20, 2));
  const DescriptorMatrix q = random_codes(12, 3);
  const Map map = make_map(std::move(seqs));
  const MethodRun run = run_fi(map, q, FloatMetric::L2, 5);
  for (std::size_t i = 0; i < q.rows(); ++i) {
    double best = 1e9;
    FrameRef at;
    for (std::uint32_t t = 0; t < 2; ++t)
      for (std::uint32_t j = 0; j < map.sequence(t).size(); ++j) {
        const double d = plain_hamming(q, i, map.sequence(t).descriptors(), j);
        if (d < best) best = d, at = {t, j};  // strict: the first (lowest id) wins ties
      }
    ASSERT_TRUE(run.best[i].present);
    EXPECT_EQ(run.best[i].match, at) << i;
    EXPECT_DOUBLE_EQ(run.best[i].score, best);
    ASSERT_EQ(run.ranked[i].size(), 5u);
    for (std::size_t k = 1; k < 5; ++k) EXPECT_LE(run.ranked[i][k - 1].score, run.ranked[i][k].score);
  }
  EXPECT_EQ(run.evaluations, 12u * 50u);
  EXPECT_EQ(run.seconds.size(), 12u);
}

TEST(EvalBaselines, AblemMatchesConcatenatedCodes) {
  const std::size_t L = 4;
  std::vector<DescriptorMatrix> seqs;
  seqs.push_back(random_codes(25, 4));
  const DescriptorMatrix q = revisit(seqs[0], 5, 15, 60, 5);
  const HammingMatrix plain = sequence_distance_matrix_by_concatenation(q, seqs[0], L);
  const Map map = make_map(std::move(seqs));
  const MethodRun run = run_ablem(map, q, L, 3);
  for (std::size_t i = 0; i < q.rows(); ++i) {
    if (i + 1 < L) {
      EXPECT_FALSE(run.best[i].present) << i;  // no full sequence yet
      continue;
    }
    // Cell (i, c): the query sequence ending at i against the map's ending at frame c
    // (cells without L frames on both sides hold the largest uint32).
    Eigen::Index c = 0;
    const double best = plain.row(static_cast<Eigen::Index>(i)).minCoeff(&c);
    ASSERT_TRUE(run.best[i].present);
    EXPECT_EQ(run.best[i].match.frame, static_cast<std::uint32_t>(c)) << i;
    EXPECT_DOUBLE_EQ(run.best[i].score, best);
    EXPECT_EQ(run.best[i].match.frame, i + 5) << i;  // the planted revisit
  }
  EXPECT_THROW(run_ablem(map, q, 0), Error);
}

// SeqSLAM written out from its definition: D, then each cell against the mean and sample
// std of its reference window, shifted by the minimum; trajectories from each start s
// through queries q - ds/2 .. q + ds/2 at frame s + floor(i * move / ds) (clipped).
struct PlainSeqSlam {
  bool present = false;
  std::uint32_t frame = 0;
  double ratio = 0;
};
std::vector<PlainSeqSlam> plain_seqslam(const DescriptorMatrix& q, const DescriptorMatrix& r,
                                        int win, int ds, int match_window) {
  const int nq = static_cast<int>(q.rows()), n = static_cast<int>(r.rows());
  std::vector<std::vector<double>> D(nq, std::vector<double>(n)), E = D;
  for (int i = 0; i < nq; ++i)
    for (int j = 0; j < n; ++j) D[i][j] = plain_hamming(q, i, r, j);
  double lo = 1e300;
  for (int i = 0; i < nq; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = std::max(0, j - win / 2), b = std::min(n - 1, j + win / 2);
      double mean = 0, var = 0;
      for (int k = a; k <= b; ++k) mean += D[i][k] / (b - a + 1);
      for (int k = a; k <= b; ++k) var += (D[i][k] - mean) * (D[i][k] - mean) / (b - a);
      E[i][j] = var > 0 ? (D[i][j] - mean) / std::sqrt(var) : 0;
      lo = std::min(lo, static_cast<double>(static_cast<float>(E[i][j])));
    }
  std::vector<PlainSeqSlam> out(nq);
  for (int qi = ds / 2; qi + ds / 2 < nq; ++qi) {
    std::vector<double> score(n, 1e300);
    std::vector<int> at(n);
    for (int s = 0; s < n; ++s)
      for (int move = 8 * ds / 10; move <= 12 * ds / 10; ++move) {
        double sum = 0;
        for (int i = 0; i <= ds; ++i)
          sum += E[qi - ds / 2 + i][std::min(n - 1, s + i * move / ds)] - lo;
        if (sum < score[s] - 1e-9) score[s] = sum, at[s] = std::min(n - 1, s + (ds / 2) * move / ds);
      }
    int b = 0;
    for (int s = 1; s < n; ++s)
      if (score[s] < score[b] - 1e-9) b = s;
    double second = 1e300;
    for (int s = 0; s < n; ++s)
      if (std::abs(s - b) > match_window / 2) second = std::min(second, score[s]);
    out[qi] = {true, static_cast<std::uint32_t>(at[b]), score[b] / second};
  }
  return out;
}

TEST(EvalBaselines, SeqSlamMatchesPlainDefinition) {
  std::vector<DescriptorMatrix> seqs;
  seqs.push_back(random_codes(60, 6));
  const DescriptorMatrix q = revisit(seqs[0], 10, 30, 90, 7);
  const auto plain = plain_seqslam(q, seqs[0], 10, 10, 10);
  const Map map = make_map(std::move(seqs));
  const MethodRun run = run_seqslam(map, q, SeqSlamConfig{}, FloatMetric::L2, 5);
  std::size_t found = 0;
  for (std::size_t i = 0; i < q.rows(); ++i) {
    ASSERT_EQ(run.best[i].present, plain[i].present) << i;
    if (!plain[i].present) continue;
    EXPECT_EQ(run.best[i].match.frame, plain[i].frame) << i;
    EXPECT_NEAR(run.best[i].score, plain[i].ratio, 1e-4) << i;
    found += run.best[i].match.frame == i + 10;
  }
  EXPECT_EQ(found, q.rows() - 10);  // every query with a full trajectory: the planted frame
  SeqSlamConfig bad;
  bad.v_min = 2;
  EXPECT_THROW(run_seqslam(map, q, bad, FloatMetric::L2), Error);
  // Online variant: the trajectory ends at the query, so the first ds queries have none.
  SeqSlamConfig causal;
  causal.centred = false;
  const MethodRun online = run_seqslam(map, q, causal, FloatMetric::L2, 5);
  EXPECT_FALSE(online.best[9].present);
  EXPECT_TRUE(online.best[10].present);
  EXPECT_EQ(online.best[29].match.frame, 39u);
}

TEST(EvalBaselines, GraphAndExactFindTheRevisit) {
  std::vector<DescriptorMatrix> seqs;
  seqs.push_back(random_codes(2000, 8));
  const DescriptorMatrix q = revisit(seqs[0], 40, 60, 50, 9);
  const Map map = make_map(std::move(seqs));
  LocalizerConfig cfg;
  // The constant-speed model (the default's background sample and traced candidates cost
  // more than a scan of this 2000-frame map), on the fixed schedule: a scan every 2 queries.
  cfg.search = SearchConfig{};
  cfg.search.relocalization_confidence = 0;
  const MethodRun graph = run_graph(map, q, cfg);
  const MethodRun exact = run_exact(map, q, cfg);
  ASSERT_TRUE(graph.decides && exact.decides);
  std::size_t g = 0, e = 0;
  for (std::size_t i = 0; i < q.rows(); ++i) {
    g += graph.decided[i].present && graph.decided[i].match.frame == i + 40;
    e += exact.decided[i].present && exact.decided[i].match.frame == i + 40;
  }
  EXPECT_GE(g, 55u);
  EXPECT_GE(e, 55u);
  EXPECT_EQ(exact.evaluations, 60u * 2000u);  // every frame at every query
  // Lazy: relocalization scans (every other query here) cost the whole map, so a map of a
  // few thousand frames is where the lazy search starts to pay.
  EXPECT_LT(graph.evaluations, exact.evaluations);
  // Those scans are counted apart: every second query (interval 2) scans the 2000 frames.
  EXPECT_GE(graph.candidate_evaluations, 29u * 2000u);
  EXPECT_LT(graph.candidate_evaluations, graph.evaluations);
  EXPECT_EQ(exact.candidate_evaluations, 0u);
  EXPECT_EQ(exact.final_path.size(), 60u);
  EXPECT_FALSE(graph.final_path.empty());
}

TEST(EvalBaselines, GraphOnACostMatrixEqualsTheGraphOnTheSameCosts) {
  std::vector<DescriptorMatrix> seqs;
  seqs.push_back(random_codes(500, 18));
  const DescriptorMatrix q = revisit(seqs[0], 100, 50, 60, 19);
  const Map map = make_map(std::move(seqs));
  // The Hamming distances the descriptor run costs, as a matrix.
  std::vector<float> values;
  for (std::size_t i = 0; i < q.rows(); ++i)
    for (std::size_t j = 0; j < 500; ++j)
      values.push_back(static_cast<float>(plain_hamming(q, i, map.sequence(0).descriptors(), j)));
  const MatrixCosts costs(q.rows(), 500, std::move(values), MatrixCosts::Values::Cost);
  const LocalizerConfig cfg;
  const MethodRun a = run_graph(map, q, cfg);
  const MethodRun b = run_graph_matrix(map, costs, cfg);
  for (std::size_t i = 0; i < q.rows(); ++i) {
    EXPECT_EQ(a.decided[i].present, b.decided[i].present) << i;
    EXPECT_EQ(a.best[i].match, b.best[i].match) << i;
    EXPECT_FLOAT_EQ(a.best[i].score, b.best[i].score) << i;
  }
  EXPECT_EQ(a.evaluations, b.evaluations);
  // A matrix whose columns are not the map's frames is refused.
  const MatrixCosts narrow(2, 7, std::vector<float>(14, 1.0f), MatrixCosts::Values::Cost);
  EXPECT_THROW(run_graph_matrix(map, narrow, cfg), Error);
}

TEST(EvalBaselines, QueryDescriptorsMustFitTheMap) {
  std::vector<DescriptorMatrix> seqs;
  seqs.push_back(random_codes(10, 1));
  const Map map = make_map(std::move(seqs));
  const DescriptorMatrix f = DescriptorMatrix::floats(3, 8);
  EXPECT_THROW(run_fi(map, f, FloatMetric::L2), Error);
  EXPECT_THROW(run_ablem(map, f, 2), Error);
}

}  // namespace
}  // namespace seqloc
