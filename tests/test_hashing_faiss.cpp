// The FAISS candidate index (faiss:FACTORY,...) against the exact scan: recall of the exact
// nearest neighbour on planted queries, true distances after re-ranking, the same candidates
// from two builds, and clear errors for bad strings and wrong inputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "hashing/candidate_index.hpp"
#include "io/error.hpp"
#include "test_util.hpp"

#ifdef SEQLOC_HAVE_FAISS
#include "hashing/faiss_index.hpp"
#endif

namespace seqloc {
namespace {

using test::unit_vectors;

std::string message_of(const std::string& spec, FloatMetric metric = FloatMetric::L2) {
  try {
    make_candidate_index(spec, metric);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

#ifdef SEQLOC_HAVE_FAISS

// Map vectors plus Gaussian noise of norm about 0.5: a true near neighbour exists.
DescriptorMatrix planted(const DescriptorMatrix& map, std::size_t n, std::uint64_t seed) {
  DescriptorMatrix q = DescriptorMatrix::floats(n, map.dims());
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0, 0.5f / std::sqrt(static_cast<float>(map.dims())));
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = rng() % map.rows();
    for (std::size_t d = 0; d < map.dims(); ++d) q.mutable_vec(i)[d] = map.vec(r)[d] + g(rng);
  }
  return q;
}

// Share of queries whose exact nearest frame is among the index's 10; also checks that every
// candidate's distance is the metric's own and the list is ordered.
double recall_at_10(CandidateIndex& index, const ExactScanIndex& exact, const DescriptorMatrix& q) {
  std::size_t hit = 0;
  for (std::size_t r = 0; r < q.rows(); ++r) {
    const Candidate nearest = exact.search(q, r, 1)[0];
    const auto got = index.search(q, r, 10);
    EXPECT_EQ(got.size(), 10u);
    for (std::size_t i = 1; i < got.size(); ++i) EXPECT_LE(got[i - 1].distance, got[i].distance);
    for (const Candidate& c : got)
      if (c.frame == nearest.frame) {
        EXPECT_EQ(c.distance, nearest.distance);
        ++hit;
      }
  }
  return static_cast<double>(hit) / static_cast<double>(q.rows());
}

TEST(FaissIndex, RecallOfTheExactNearestOnPlantedQueries) {
  // 10k x 96 unit vectors in two sequences, 200 planted queries; bound 0.95 for each kind
  // of index (HNSW on the vectors, IVF lists of the vectors, a random rotation to 64 dims in
  // front of HNSW, re-ranked on the map's vectors). PQ codes are left out: training them
  // took 87 s at 6000 x 64 with Debian's FAISS 1.7.3 and reference BLAS on this machine.
  const DescriptorMatrix a = unit_vectors(6'000, 96, 31), b = unit_vectors(4'000, 96, 32);
  DescriptorMatrix all = DescriptorMatrix::floats(10'000, 96);
  for (std::size_t r = 0; r < 10'000; ++r)
    std::copy_n(r < 6'000 ? a.vec(r) : b.vec(r - 6'000), 96, all.mutable_vec(r));
  const DescriptorMatrix q = planted(all, 200, 33);
  for (FloatMetric metric : {FloatMetric::L2, FloatMetric::Cosine}) {
    ExactScanIndex exact(metric);
    exact.add_sequence(a), exact.add_sequence(b);
    for (const std::string spec :
         {"faiss:HNSW32", "faiss:IVF64,Flat,nprobe=8", "faiss:RR48,HNSW32,rerank=4"}) {
      auto index = make_candidate_index(spec, metric);
      index->add_sequence(a), index->add_sequence(b);
      const double recall = recall_at_10(*index, exact, q);
      EXPECT_GE(recall, 0.95) << spec << " " << to_string(metric);
      // It looked at a part of the map, not all of it.
      EXPECT_LT(index->last_search_cost(), 10'000u / 2) << spec;
      EXPECT_GT(index->memory_bytes(), 0u) << spec;
    }
  }
}

TEST(FaissIndex, SmallMapsAreScannedAndTwoBuildsGiveTheSameCandidates) {
  const DescriptorMatrix a = unit_vectors(500, 64, 41), q = unit_vectors(20, 64, 42);
  ExactScanIndex exact;
  auto small = make_candidate_index("faiss:HNSW16", FloatMetric::L2);  // scan=2000: exact
  exact.add_sequence(a), small->add_sequence(a);
  for (std::size_t r = 0; r < q.rows(); ++r) {
    const auto got = small->search(q, r, 10), want = exact.search(q, r, 10);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].frame, want[i].frame);
  }
  const DescriptorMatrix m = unit_vectors(6'000, 64, 43);
  for (const std::string spec : {"faiss:HNSW16,ef=16,scan=0", "faiss:IVF64,Flat,scan=0"}) {
    auto one = make_candidate_index(spec, FloatMetric::L2);
    auto two = make_candidate_index(spec, FloatMetric::L2);
    one->add_sequence(m), two->add_sequence(m);
    for (std::size_t r = 0; r < q.rows(); ++r) {
      const auto x = one->search(q, r, 10), y = two->search(q, r, 10);
      ASSERT_EQ(x.size(), y.size()) << spec;
      for (std::size_t i = 0; i < x.size(); ++i) EXPECT_EQ(x[i].frame, y[i].frame) << spec;
    }
  }
  // k larger than the map: every frame once.
  auto tiny = make_candidate_index("faiss:HNSW8,scan=0", FloatMetric::L2);
  const DescriptorMatrix t = unit_vectors(7, 64, 44);
  tiny->add_sequence(t);
  EXPECT_EQ(tiny->search(q, 0, 10).size(), 7u);
  EXPECT_TRUE(make_candidate_index("faiss:HNSW8", FloatMetric::L2)->search(q, 0, 5).empty());
}

TEST(FaissIndex, WrongInputsAreErrors) {
  auto index = make_candidate_index("faiss:HNSW16,scan=0", FloatMetric::L2);
  index->add_sequence(unit_vectors(100, 64, 51));
  EXPECT_THROW(index->add_sequence(unit_vectors(10, 32, 52)), Error);
  EXPECT_THROW(index->add_sequence(DescriptorMatrix::binary(10, 64)), Error);
  EXPECT_THROW(index->search(unit_vectors(1, 32, 53), 0, 5), Error);
  EXPECT_THROW(index->search(DescriptorMatrix::binary(1, 64), 0, 5), Error);
  // A PQ that does not divide the map's dimension: said when the index is built.
  auto pq = make_candidate_index("faiss:PQ7,scan=0", FloatMetric::L2);
  pq->add_sequence(unit_vectors(300, 64, 54));
  try {
    pq->build();
    ADD_FAILURE() << "PQ7 on 64 dims was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("faiss:PQ7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("64-d"), std::string::npos) << e.what();
  }
}

TEST(FaissIndex, BadStringsNameTheStringAndTheProblem) {
  EXPECT_NE(message_of("faiss").find("factory string"), std::string::npos);
  EXPECT_NE(message_of("faiss:").find("factory string"), std::string::npos);
  EXPECT_NE(message_of("faiss:NoSuchIndex12").find("FAISS refuses the factory string"),
            std::string::npos);
  EXPECT_NE(message_of("faiss:HNSW32,ef=0").find("'ef' must be in [1"), std::string::npos);
  EXPECT_NE(message_of("faiss:HNSW32,ef=x").find("whole number"), std::string::npos);
  EXPECT_NE(message_of("faiss:HNSW32,speed=3").find("unknown parameter 'speed'"),
            std::string::npos);
  EXPECT_NE(message_of("faiss:HNSW32,,ef=3").find("empty part"), std::string::npos);
  EXPECT_NE(message_of("faiss:HNSW32,ef=3,").find("empty part"), std::string::npos);
  EXPECT_NE(message_of("faiss:ef=3").find("no FAISS factory string"), std::string::npos);
  EXPECT_NE(message_of("faiss:IVF16,ef=3,Flat").find("after the parameters"), std::string::npos);
  EXPECT_NE(message_of("faiss:NoSuchIndex12").find("'faiss:NoSuchIndex12'"), std::string::npos);
  // Parameters as written come back in the name.
  EXPECT_EQ(make_candidate_index("faiss:IVF64,PQ8,nprobe=4", FloatMetric::L2)->name(),
            "faiss:IVF64,PQ8,ef=64,efc=40,nprobe=4,train=65536,rerank=2,scan=2000");
}

#else

TEST(FaissIndex, ABuildWithoutFaissSaysSo) {
  EXPECT_NE(message_of("faiss:HNSW32").find("no FAISS support"), std::string::npos);
}

#endif

}  // namespace
}  // namespace seqloc
