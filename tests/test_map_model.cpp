// maps/: the in-memory model (PathPool, Sequence, Map and its CSR of M(j, t)), the spatial
// correspondences against a plain O(n m) scan, the local projection, and the topology.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "io/error.hpp"
#include "maps/correspondences.hpp"
#include "maps/map.hpp"
#include "maps/positions.hpp"
#include "maps/topology.hpp"
#include "test_util.hpp"

#include <boost/range/iterator_range.hpp>

namespace seqloc {
namespace {

DescriptorSpec test_spec(std::size_t bits = 256) {
  DescriptorSpec s;
  s.kind = DescriptorKind::Binary;
  s.dims = bits;
  s.method = "ldb";
  s.channels = {"grey"};
  s.ldb_selection = "even256";
  s.ldb_fingerprint = 42;
  return s;
}

using test::random_codes;

Sequence make_sequence(const std::string& name, std::vector<Position> positions,
                       std::uint64_t seed = 1) {
  SequenceParts p;
  p.name = name;
  p.descriptors = random_codes(positions.size(), 256, seed);
  p.positions = std::move(positions);
  return Sequence(std::move(p));
}

std::vector<Position> random_positions(std::size_t n, double extent, std::uint64_t seed,
                                       double unknown_fraction = 0.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, extent), f(0.0, 1.0);
  std::vector<Position> p(n);
  for (auto& q : p) {
    if (f(rng) < unknown_fraction) continue;
    // Coarse values make exact ties (equal distances) common, so the tie rule is tested.
    q = {std::round(u(rng)), std::round(u(rng))};
  }
  return p;
}

// The plain reference: for every frame of a, the nearest frame of b within r (ties to the
// lower row), both ways.
std::set<std::pair<std::uint32_t, std::uint32_t>> brute_force(const Sequence& a, const Sequence& b,
                                                              double r) {
  std::set<std::pair<std::uint32_t, std::uint32_t>> out;
  auto scan = [&](const Sequence& from, const Sequence& to, bool from_is_a) {
    for (std::uint32_t i = 0; i < from.size(); ++i) {
      const Position p = from.position(i);
      if (!p.known()) continue;
      double best = INFINITY;
      std::int64_t best_j = -1;
      for (std::uint32_t j = 0; j < to.size(); ++j) {
        const Position q = to.position(j);
        if (!q.known()) continue;
        const double d2 = (p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y);
        if (d2 <= r * r && d2 < best) {
          best = d2;
          best_j = j;
        }
      }
      if (best_j < 0) continue;
      if (from_is_a)
        out.insert({i, static_cast<std::uint32_t>(best_j)});
      else
        out.insert({static_cast<std::uint32_t>(best_j), i});
    }
  };
  scan(a, b, true);
  scan(b, a, false);
  return out;
}

TEST(PathPool, KeepsCommonPrefixAndSuffixOnce) {
  const std::vector<std::string> paths = {"/data/d1/frame_000001.png", "/data/d1/frame_000002.png",
                                          "/data/d1/frame_000113.png"};
  const PathPool pool = PathPool::build(paths);
  ASSERT_EQ(pool.size(), 3u);
  EXPECT_EQ(pool.prefix(), "/data/d1/frame_000");
  EXPECT_EQ(pool.suffix(), ".png");
  for (std::size_t i = 0; i < paths.size(); ++i) EXPECT_EQ(pool.at(i), paths[i]);
  EXPECT_EQ(pool.middle(2), "113");
}

TEST(PathPool, PrefixAndSuffixNeverOverlap) {
  const std::vector<std::string> paths = {"a1.png", "a11.png", "a1.png", "b"};
  const PathPool pool = PathPool::build(paths);
  for (std::size_t i = 0; i < paths.size(); ++i) EXPECT_EQ(pool.at(i), paths[i]);
  const PathPool same = PathPool::build(std::vector<std::string>{"x", "x"});
  EXPECT_EQ(same.at(0), "x");
  EXPECT_EQ(same.at(1), "x");
}

TEST(Sequence, StoresIndicesAsAProgressionWhenTheyAreOne) {
  SequenceParts p;
  p.name = "v";
  p.descriptors = random_codes(4, 256, 3);
  p.indices = {5, 8, 11, 14};
  p.source_kind = SourceKind::Video;
  p.video = "/x.mp4";
  const Sequence s(std::move(p));
  EXPECT_EQ(s.index(3), 14u);
  EXPECT_EQ(s.row_of_index(11), 2u);
  EXPECT_FALSE(s.row_of_index(12).has_value());
  EXPECT_EQ(s.source(1), "/x.mp4");

  SequenceParts q;
  q.name = "gaps";
  q.descriptors = random_codes(3, 256, 4);
  q.indices = {0, 1, 7};
  const Sequence g(std::move(q));
  EXPECT_EQ(g.index(2), 7u);
  EXPECT_EQ(g.row_of_index(7), 2u);
}

TEST(Sequence, RefusesBadParts) {
  auto parts = [] {
    SequenceParts p;
    p.name = "s";
    p.descriptors = random_codes(3, 256, 1);
    return p;
  };
  SequenceParts p = parts();
  p.name = "a/b";
  EXPECT_THROW(Sequence(std::move(p)), Error);
  p = parts();
  p.indices = {0, 2, 1};
  EXPECT_THROW(Sequence(std::move(p)), Error);
  p = parts();
  p.positions.resize(2);
  EXPECT_THROW(Sequence(std::move(p)), Error);
  p = parts();
  p.source_kind = SourceKind::Images;  // no paths
  EXPECT_THROW(Sequence(std::move(p)), Error);
  p = parts();
  p.descriptors = DescriptorMatrix::binary(0, 256);
  EXPECT_THROW(Sequence(std::move(p)), Error);
}

TEST(Sequence, UnknownColumnsCostNothing) {
  SequenceParts p;
  p.name = "s";
  p.descriptors = random_codes(3, 256, 1);
  p.timestamps.assign(3, std::nan(""));
  p.positions.assign(3, Position{});
  const Sequence s(std::move(p));
  EXPECT_FALSE(s.has_timestamps());
  EXPECT_FALSE(s.has_positions());
  EXPECT_FALSE(s.frame(1).position.has_value());
}

TEST(Map, CorrespondencesAreSymmetricSortedAndDeduplicated) {
  Map map(test_spec());
  map.add_sequence(make_sequence("a", random_positions(5, 10, 1)));
  map.add_sequence(make_sequence("b", random_positions(4, 10, 2)));
  map.add_sequence(make_sequence("c", random_positions(3, 10, 3)));
  map.add_correspondences({{{0, 1}, {1, 2}}, {{2, 0}, {0, 1}}, {{1, 2}, {0, 1}}, {{0, 4}, {1, 0}}});
  EXPECT_EQ(map.correspondence_count(), 3u);
  const auto m01 = map.corresponding(0, 1);
  ASSERT_EQ(m01.size(), 2u);
  EXPECT_EQ(map.ref(m01[0]), (FrameRef{1, 2}));
  EXPECT_EQ(map.ref(m01[1]), (FrameRef{2, 0}));
  ASSERT_EQ(map.corresponding(1, 2).size(), 1u);
  EXPECT_EQ(map.ref(map.corresponding(1, 2)[0]), (FrameRef{0, 1}));
  EXPECT_TRUE(map.corresponding(0, 0).empty());
  EXPECT_EQ(map.id(2, 0), 9u);
  EXPECT_EQ(map.ref(9), (FrameRef{2, 0}));
  // Appending a sequence keeps every pair.
  map.add_sequence(make_sequence("d", random_positions(2, 10, 4)));
  EXPECT_EQ(map.correspondence_count(), 3u);
  EXPECT_EQ(map.corresponding(0, 4).size(), 1u);
  const auto all = map.correspondences();
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].a, (FrameRef{0, 1}));
}

TEST(Map, RefusesBadSequencesAndPairs) {
  Map map(test_spec());
  map.add_sequence(make_sequence("a", random_positions(3, 10, 1)));
  EXPECT_THROW(map.add_sequence(make_sequence("a", random_positions(3, 10, 1))), Error);
  SequenceParts p;
  p.name = "short";
  p.descriptors = random_codes(2, 128, 1);
  try {
    map.add_sequence(Sequence(std::move(p)));
    FAIL() << "a 128-bit sequence in a 256-bit map";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("128"), std::string::npos) << e.what();
  }
  map.add_sequence(make_sequence("b", random_positions(3, 10, 2)));
  EXPECT_THROW(map.add_correspondences({{{0, 0}, {0, 1}}}), Error);  // one sequence
  EXPECT_THROW(map.add_correspondences({{{0, 0}, {1, 3}}}), Error);  // no frame 3
}

class SpatialIndexes : public ::testing::TestWithParam<SpatialIndex> {};

TEST_P(SpatialIndexes, AgreeWithThePlainScan) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    Map map(test_spec());
    map.add_sequence(make_sequence("a", random_positions(300, 400, seed, 0.1)));
    map.add_sequence(make_sequence("b", random_positions(200, 400, seed + 100, 0.1)));
    for (double r : {1.0, 7.0, 25.0, 1000.0}) {
      const auto got = correspondences_by_position(map, 0, 1, r, GetParam());
      std::set<std::pair<std::uint32_t, std::uint32_t>> g;
      for (const auto& c : got) {
        EXPECT_EQ(c.a.sequence, 0u);
        EXPECT_EQ(c.b.sequence, 1u);
        g.insert({c.a.frame, c.b.frame});
      }
      EXPECT_EQ(g.size(), got.size()) << "duplicates";
      EXPECT_EQ(g, brute_force(map.sequence(0), map.sequence(1), r))
          << "seed " << seed << " radius " << r;
    }
  }
}

TEST_P(SpatialIndexes, NegativeCoordinatesAndExactRadius) {
  Map map(test_spec());
  map.add_sequence(make_sequence("a", {{-50, -50}, {0, 0}, {10, 0}}));
  map.add_sequence(make_sequence("b", {{-50, -25}, {25, 0}, {1e6, 1e6}}));
  const auto got = correspondences_by_position(map, 0, 1, 25.0, GetParam());
  std::set<std::pair<std::uint32_t, std::uint32_t>> g;
  for (const auto& c : got) g.insert({c.a.frame, c.b.frame});
  // (-50,-50)-(-50,-25) is exactly 25 m: within. (0,0) and (10,0) both reach (25,0);
  // (25,0)'s nearest is (10,0).
  EXPECT_EQ(g, (std::set<std::pair<std::uint32_t, std::uint32_t>>{{0, 0}, {1, 1}, {2, 1}}));
}

INSTANTIATE_TEST_SUITE_P(Maps, SpatialIndexes,
                         ::testing::Values(SpatialIndex::Grid, SpatialIndex::KdTree));

TEST(Correspondences, ByFrameIndex) {
  Map map(test_spec());
  SequenceParts a;
  a.name = "a";
  a.descriptors = random_codes(4, 256, 1);
  a.indices = {0, 1, 2, 5};
  map.add_sequence(Sequence(std::move(a)));
  SequenceParts b;
  b.name = "b";
  b.descriptors = random_codes(3, 256, 2);
  b.indices = {1, 2, 5};
  map.add_sequence(Sequence(std::move(b)));
  const auto got = correspondences_by_index(map, 0, 1);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].a, (FrameRef{0, 1}));
  EXPECT_EQ(got[0].b, (FrameRef{1, 0}));
  EXPECT_EQ(got[2].a, (FrameRef{0, 3}));
  EXPECT_EQ(got[2].b, (FrameRef{1, 2}));
}

TEST(LocalProjection, MetresAboutTheOriginAndBack) {
  const LocalProjection p(59.9139, 10.7522);  // Oslo
  const Position o = p.to_local(59.9139, 10.7522);
  EXPECT_NEAR(o.x, 0.0, 1e-9);
  EXPECT_NEAR(o.y, 0.0, 1e-9);
  // One arc-minute of latitude is about 1855 m at 60 degrees (WGS84 meridional radius),
  // one of longitude about cos(60) of the equator's 1855 m.
  const Position n = p.to_local(59.9139 + 1.0 / 60, 10.7522);
  EXPECT_NEAR(n.y, 1855.0, 3.0);
  const Position e = p.to_local(59.9139, 10.7522 + 1.0 / 60);
  EXPECT_NEAR(e.x, 1855.3 * std::cos(59.9139 * M_PI / 180) * 1.0034, 3.0);
  double lat = 0, lon = 0;
  p.to_latlon(p.to_local(59.95, 10.70), lat, lon);
  EXPECT_NEAR(lat, 59.95, 1e-12);
  EXPECT_NEAR(lon, 10.70, 1e-12);
  EXPECT_THROW(LocalProjection(95, 0), Error);
}

TEST(Topology, PlacesAreComponentsOfCorrespondenceEdges) {
  Map map(test_spec());
  map.add_sequence(make_sequence("a", random_positions(4, 10, 1)));
  map.add_sequence(make_sequence("b", random_positions(3, 10, 2)));
  map.add_sequence(make_sequence("c", random_positions(2, 10, 3)));
  // a1-b0-c1 one place (through b0), a2-b1 another; the rest are places of their own.
  map.add_correspondences({{{0, 1}, {1, 0}}, {{1, 0}, {2, 1}}, {{0, 2}, {1, 1}}});
  const MapTopology topo(map);
  EXPECT_EQ(topo.place_count(), 9u - 3u);
  EXPECT_EQ(topo.shared_place_count(), 2u);
  const std::uint32_t p = topo.place_of(map.id(0, 1));
  EXPECT_EQ(topo.place_of(map.id(2, 1)), p);
  const auto members = topo.place(p);
  ASSERT_EQ(members.size(), 3u);
  EXPECT_EQ(map.ref(members[0]), (FrameRef{0, 1}));
  EXPECT_EQ(map.ref(members[1]), (FrameRef{1, 0}));
  EXPECT_EQ(map.ref(members[2]), (FrameRef{2, 1}));
  EXPECT_NE(topo.place_of(map.id(0, 0)), p);
  EXPECT_NE(topo.place_of(map.id(0, 2)), p);
  // Consecutive edges are in the graph too, but do not join places.
  EXPECT_NE(topo.place_of(map.id(0, 0)), topo.place_of(map.id(0, 1)));
  const auto& g = topo.graph();
  EXPECT_EQ(boost::num_vertices(g), 9u);
  std::size_t consecutive = 0, corr = 0;
  for (auto e : boost::make_iterator_range(boost::edges(g)))
    (g[e].kind == TopologyEdgeKind::Consecutive ? consecutive : corr)++;
  EXPECT_EQ(consecutive, 2u * (3 + 2 + 1));
  EXPECT_EQ(corr, 2u * 3);
}

}  // namespace
}  // namespace seqloc
