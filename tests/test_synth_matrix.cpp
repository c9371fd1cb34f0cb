// The synthetic similarity matrix of `seqloc synth matrix` (synth/synth_matrix.hpp): its
// shape, determinism, the values on and beside the path and elsewhere, the detour rows
// (background only), the speed segments and the jump, the truth and the files.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>

#include "eval/eval_truth.hpp"
#include "io/npy.hpp"
#include "synth/synth_matrix.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

// The spec at a tenth of the size: 400 queries x 2000 references, the path from 100,
// queries 160-199 off the map, then the path resuming at 1200.
SynthMatrixOptions small() {
  SynthMatrixOptions o;
  o.queries = 400;
  o.references = 2000;
  o.start_reference = 100;
  o.detour_start = 160;
  o.detour_length = 40;
  o.resume_reference = 1200;
  o.segment_min = 20;
  o.segment_max = 40;
  return o;
}

struct Stats {
  double mean = 0, sd = 0, max = -1e9;
  std::size_t n = 0;
};
template <typename F>
Stats stats(const SynthMatrix& m, F take) {
  Stats s;
  double sum = 0, sq = 0;
  for (std::size_t q = 0; q < m.rows; ++q)
    for (std::size_t j = 0; j < m.cols; ++j)
      if (take(q, j)) {
        const double v = m.values[q * m.cols + j];
        sum += v;
        sq += v * v;
        s.max = std::max(s.max, v);
        ++s.n;
      }
  s.mean = sum / static_cast<double>(s.n);
  s.sd = std::sqrt(sq / static_cast<double>(s.n) - s.mean * s.mean);
  return s;
}

TEST(SynthMatrix, ShapeDeterminismAndValues) {
  const SynthMatrixOptions o = small();
  const SynthMatrix m = make_synth_matrix(o);
  ASSERT_EQ(m.rows, 400u);
  ASSERT_EQ(m.cols, 2000u);
  ASSERT_EQ(m.values.size(), 400u * 2000u);
  // The same options give the same values; another seed others.
  EXPECT_EQ(make_synth_matrix(o).values, m.values);
  SynthMatrixOptions o2 = o;
  o2.seed = 2;
  EXPECT_NE(make_synth_matrix(o2).values, m.values);

  // Path cells N(0.8, 0.03), neighbours N(0.55, 0.05), background N(0.3, 0.05).
  auto path = [&](std::size_t q, std::size_t j) { return m.on_map(q) && j == m.true_reference(q); };
  auto beside = [&](std::size_t q, std::size_t j) {
    return m.on_map(q) && (j + 1 == m.true_reference(q) || j == m.true_reference(q) + 1);
  };
  auto background = [&](std::size_t q, std::size_t j) {
    return !m.on_map(q) || (j + 1 < m.true_reference(q) || j > m.true_reference(q) + 1);
  };
  const Stats p = stats(m, path), b = stats(m, beside), g = stats(m, background);
  EXPECT_EQ(p.n, 360u);
  EXPECT_NEAR(p.mean, 0.8, 0.005);
  EXPECT_NEAR(p.sd, 0.03, 0.005);
  EXPECT_NEAR(b.mean, 0.55, 0.01);
  EXPECT_NEAR(b.sd, 0.05, 0.01);
  EXPECT_NEAR(g.mean, 0.3, 0.001);
  EXPECT_NEAR(g.sd, 0.05, 0.001);
  // Every on-map row peaks at its true reference.
  for (std::size_t q = 0; q < m.rows; ++q) {
    if (!m.on_map(q)) continue;
    const float* row = m.values.data() + q * m.cols;
    EXPECT_EQ(static_cast<std::size_t>(std::max_element(row, row + m.cols) - row),
              m.true_reference(q))
        << q;
  }
  // The detour rows are background only: their mean and spread, and no path-like cell.
  auto detour = [&](std::size_t q, std::size_t) { return q >= 160 && q < 200; };
  const Stats d = stats(m, detour);
  EXPECT_NEAR(d.mean, 0.3, 0.002);
  EXPECT_NEAR(d.sd, 0.05, 0.002);
  EXPECT_LT(d.max, 0.3 + 6 * 0.05);
  for (std::size_t q = 160; q < 200; ++q) EXPECT_FALSE(m.on_map(q)) << q;
}

TEST(SynthMatrix, PathSegmentsSpeedsAndTheJump) {
  const SynthMatrix m = make_synth_matrix(small());
  EXPECT_DOUBLE_EQ(m.position[0], 100.0);
  EXPECT_DOUBLE_EQ(m.position[200], 1200.0);  // resumes after the detour
  EXPECT_TRUE(m.on_map(159));
  // Segments cover every query in order; path speeds in U(0.8, 1.2), lengths <= 40 (a
  // segment may be cut by the detour); positions move by the segment's speed.
  std::size_t next = 0, detours = 0;
  for (const SynthMatrixSegment& s : m.segments) {
    EXPECT_EQ(s.first_query, next);
    next += s.queries;
    if (s.kind == SynthMatrixSegmentKind::Detour) {
      ++detours;
      EXPECT_EQ(s.first_query, 160u);
      EXPECT_EQ(s.queries, 40u);
      continue;
    }
    ASSERT_EQ(s.kind, SynthMatrixSegmentKind::Path);
    EXPECT_GE(s.speed, 0.8);
    EXPECT_LE(s.speed, 1.2);
    EXPECT_LE(s.queries, 40u);
    EXPECT_DOUBLE_EQ(m.position[s.first_query], s.start_position);
    for (std::size_t q = s.first_query + 1; q < s.first_query + s.queries; ++q)
      EXPECT_NEAR(m.position[q] - m.position[q - 1], s.speed, 1e-9) << q;
  }
  EXPECT_EQ(next, 400u);
  EXPECT_EQ(detours, 1u);
  // Truth: round(position) +-1, none off the map.
  const auto t = m.truth(1);
  EXPECT_EQ(t[0], (std::vector<std::size_t>{99, 100, 101}));
  EXPECT_TRUE(t[170].empty());
  EXPECT_EQ(t[200], (std::vector<std::size_t>{1199, 1200, 1201}));
}

TEST(SynthMatrix, FastSpeedsLeaveTheMapAtItsEnd) {
  SynthMatrixOptions o = small();
  o.speed_min = 0.25;
  o.speed_max = 4;
  o.resume_reference = 1700;
  const SynthMatrix m = make_synth_matrix(o);
  double lo = 1e9, hi = 0;
  for (const auto& s : m.segments)
    if (s.kind == SynthMatrixSegmentKind::Path)
      lo = std::min(lo, s.speed), hi = std::max(hi, s.speed);
  EXPECT_GE(lo, 0.25);
  EXPECT_LE(hi, 4.0);
  EXPECT_GT(hi - lo, 1.0);
  // 200 queries from 1700 at about 2 a query on average: past reference 1999 the queries
  // are off the map.
  ASSERT_EQ(m.segments.back().kind, SynthMatrixSegmentKind::BeyondMap);
  EXPECT_FALSE(m.on_map(399));
  for (std::size_t q = 0; q < m.rows; ++q)
    if (m.on_map(q)) {
      EXPECT_LT(m.true_reference(q), 2000u) << q;
    }
}

TEST(SynthMatrix, BadOptionsAreRefusedByName) {
  auto msg = [](auto change) {
    SynthMatrixOptions o = small();
    change(o);
    return test::error_message([&] { make_synth_matrix(o); });
  };
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.speed_min = 0; }).find("speeds"), std::string::npos);
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.speed_max = 0.5; }).find("min <= max"),
            std::string::npos);
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.detour_start = 390; }).find("detour"),
            std::string::npos);
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.start_reference = 2000; }).find("start reference"),
            std::string::npos);
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.queries = 0; }).find("queries"), std::string::npos);
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.segment_min = 0; }).find("segment"),
            std::string::npos);
  EXPECT_NE(msg([](SynthMatrixOptions& o) { o.path_sigma = -1; }).find("path_sigma"),
            std::string::npos);
}

TEST(SynthMatrix, FilesReadBackAsMatrixAndTruth) {
  test::TempDir dir;
  const SynthMatrixOptions o = small();
  const SynthMatrix m = make_synth_matrix(o);
  const SynthMatrixFiles f = write_synth_matrix(dir.file("m"), m, o);
  const FloatMatrix back = read_npy_float_matrix(f.similarity);
  ASSERT_EQ(back.rows, 400u);
  ASSERT_EQ(back.cols, 2000u);
  EXPECT_EQ(back.values, m.values);
  // The truth CSV is the matching-set format of `seqloc eval --gt`.
  const GroundTruth gt = truth_from_csv(f.truth, 0, 2000, 400);
  const auto t = m.truth(1);
  ASSERT_EQ(gt.queries(), 400u);
  for (std::size_t q = 0; q < 400; ++q) {
    ASSERT_EQ(gt.matches[q].size(), t[q].size()) << q;
    for (std::size_t i = 0; i < t[q].size(); ++i) EXPECT_EQ(gt.matches[q][i].frame, t[q][i]);
  }
  EXPECT_EQ(gt.queries_with_match(), 360u);
  const std::string seg = test::slurp(f.segments);
  EXPECT_EQ(seg.substr(0, seg.find('\n')), "first_query,queries,kind,speed,start_position");
  EXPECT_NE(seg.find("\n160,40,detour,,\n"), std::string::npos) << seg;
  EXPECT_NE(test::slurp(f.positions).find("\n170,,,0\n"), std::string::npos);
  const auto manifest = nlohmann::json::parse(test::slurp(f.manifest));
  EXPECT_EQ(manifest["resume_reference"].get<double>(), 1200.0);
  EXPECT_EQ(manifest["segments"].size(), m.segments.size());
}

}  // namespace
}  // namespace seqloc
