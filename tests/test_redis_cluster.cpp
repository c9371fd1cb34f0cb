// The Redis Cluster candidate index against a real local cluster (scripts/redis-cluster.sh:
// 3 masters, 3 replicas): the same candidates as the in-process lsh index (binary and
// float), publishing (batched, resumable, only new sequences, refusing another map), and a
// master killed with kill -9 in the middle of a stream of queries. Each test starts and
// stops its own cluster; without redis-server the tests skip saying so.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>

#include "engine/localizer.hpp"
#include "hashing/candidate_index.hpp"
#include "hashing/lsh_index.hpp"
#include "hashing_test_util.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"
#include "test_util.hpp"
#ifdef SEQLOC_HAVE_REDIS
#include "hashing/redis/cluster.hpp"
#include "hashing/redis/index.hpp"
#include "hashing/redis/publish.hpp"
#endif

namespace seqloc {
namespace {

using test::random_codes;

TEST(RedisIndex, WithoutACluster) {
#ifndef SEQLOC_HAVE_REDIS
  EXPECT_THROW(make_candidate_index("redis:nodes=127.0.0.1:1", FloatMetric::L2), Error);
  GTEST_SKIP() << "built without hiredis: the factory refuses redis: (checked)";
#else
  // The factory string: nodes are required and checked; numbers as for lsh.
  EXPECT_NE(test::error_message([] { make_candidate_index("redis", FloatMetric::L2); }).find("nodes="),
            std::string::npos);
  EXPECT_NE(test::error_message([] { make_candidate_index("redis:nodes=localhost", FloatMetric::L2); })
                .find("HOST:PORT"),
            std::string::npos);
  EXPECT_NE(test::error_message([] { make_candidate_index("redis:nodes=a:1,key=x", FloatMetric::L2); })
                .find("whole number"),
            std::string::npos);
  EXPECT_NE(test::error_message([] { make_candidate_index("redis:nodes=a:1,prefix=a{b}", FloatMetric::L2); })
                .find("prefix"),
            std::string::npos);
  EXPECT_EQ(make_candidate_index("redis:nodes=127.0.0.1:7000+127.0.0.1:7001,key=16", FloatMetric::L2)->name(),
            "redis:nodes=127.0.0.1:7000+127.0.0.1:7001,prefix=seqloc,tables=6,key=16,probe=1,seed=1,scan=2000");
  // The cluster routing of the spec: CRC16 XModem ("123456789" -> 0x31C3), hash tags.
  EXPECT_EQ(redis::Cluster::crc16("123456789"), 0x31C3);
  EXPECT_EQ(redis::Cluster::slot_of("foo"), 12182);  // CLUSTER KEYSLOT foo
  EXPECT_EQ(redis::Cluster::slot_of("{user1000}.following"), redis::Cluster::slot_of("user1000"));
  EXPECT_EQ(redis::Cluster::slot_of("foo{}{bar}"), redis::Cluster::slot_of("foo{}{bar}"));
  EXPECT_NE(redis::Cluster::slot_of("foo{}{bar}"), redis::Cluster::slot_of("bar"));
  // Nothing listens on port 1: the check says which nodes it tried.
  const DescriptorMatrix a = random_codes(100, 256, 1);
  auto index = make_candidate_index("redis:nodes=127.0.0.1:1,timeout=200,retry=0", FloatMetric::L2);
  index->add_sequence(a);
  try {
    index->check();
    FAIL() << "an unreachable cluster was accepted";
  } catch (const IndexUnavailable& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:1"), std::string::npos) << e.what();
  }
  // Records are packed codes or float32 rows: a float16 map is refused by the index and by
  // publishing, before anything reaches a cluster (--replace would have emptied it).
  const DescriptorMatrix h = test::unit_vectors(10, 8, 1).to_float16();
  auto fi = make_candidate_index("redis:nodes=127.0.0.1:1,timeout=200,retry=0", FloatMetric::L2);
  EXPECT_NE(test::error_message([&] { fi->add_sequence(h); }).find("stores its floats as float16"),
            std::string::npos);
  PublishOptions po;
  po.nodes = {"127.0.0.1:1"};
  po.replace = true;
  const std::string msg = test::error_message([&] { (void)publish_index({&h}, po); });
  EXPECT_NE(msg.find("stores its floats as float16"), std::string::npos) << msg;
#endif
}

#ifdef SEQLOC_HAVE_REDIS

// Output and exit code of a shell command.
test::CommandRun shell(const std::string& cmd) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return {-1, ""};
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

const std::string kScript = std::string(SEQLOC_SOURCE_DIR) + "/scripts/redis-cluster.sh";

// A cluster for one test, stopped when it goes out of scope.
class LocalCluster {
 public:
  LocalCluster() {
    const auto r = shell("'" + kScript + "' start '" + dir_.file("cluster") + "'");
    code_ = r.code;
    out_ = r.out;
    if (code_ == 0) {
      const auto last = out_.find_last_not_of('\n');
      const auto line = out_.rfind('\n', last);
      nodes_ = out_.substr(line == std::string::npos ? 0 : line + 1,
                           last - (line == std::string::npos ? 0 : line + 1) + 1);
    }
  }
  ~LocalCluster() { shell("'" + kScript + "' stop '" + dir_.file("cluster") + "'"); }
  bool absent() const { return code_ == 77; }
  bool ok() const { return code_ == 0; }
  const std::string& output() const { return out_; }
  const std::string& nodes() const { return nodes_; }  // "127.0.0.1:P,..."
  std::string plus_nodes() const {
    std::string s = nodes_;
    for (char& c : s)
      if (c == ',') c = '+';
    return s;
  }
  test::CommandRun script(const std::string& args) const {
    return shell("'" + kScript + "' " + args);
  }
  std::string dir() const { return dir_.file("cluster"); }

 private:
  test::TempDir dir_;
  int code_ = -1;
  std::string out_, nodes_;
};

#define START_CLUSTER(c)                                                              \
  LocalCluster c;                                                                     \
  if (c.absent()) GTEST_SKIP() << "redis-server / redis-cli not installed: " << c.output(); \
  ASSERT_TRUE(c.ok()) << c.output()

// Map rows with `flips` random bits flipped: each query has a near neighbour.
DescriptorMatrix planted(const DescriptorMatrix& seq, std::size_t n, std::size_t flips,
                         std::uint64_t seed) {
  DescriptorMatrix q = DescriptorMatrix::binary(n, seq.dims());
  std::mt19937_64 rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = rng() % seq.rows();
    for (std::size_t b = 0; b < seq.dims(); ++b) q.set_bit(i, b, seq.bit(r, b));
    for (std::size_t f = 0; f < flips; ++f) {
      const std::size_t b = rng() % seq.dims();
      q.set_bit(i, b, !q.bit(i, b));
    }
  }
  return q;
}

using test::unit_vectors;

using test::expect_same;

TEST(RedisIndex, PublishedMapGivesTheInProcessCandidates) {
  START_CLUSTER(cluster);
  const std::vector<std::string> nodes = redis::parse_node_list(cluster.nodes(), "test");
  const DescriptorMatrix a = random_codes(12'000, 256, 1), b = random_codes(6'000, 256, 2);
  const DescriptorMatrix qa = planted(a, 100, 16, 3), qb = planted(b, 100, 16, 4);
  const std::string params = "tables=6,key=10,probe=1,seed=3,scan=0";

  // Sequence a alone, interrupted after 3 batches (small batches: many of them).
  PublishOptions po;
  po.nodes = nodes;
  po.lsh = LshParams{6, 10, 1, 3, 0};
  po.map_name = "town";
  po.batch_records = 1000;
  po.progress = [](const PublishProgress& p) {
    if (p.batch == 3) throw std::runtime_error("interrupted");
  };
  EXPECT_THROW(publish_index({&a}, po), std::runtime_error);
  // Not published yet: a client refuses the cluster.
  auto early = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + "," + params, FloatMetric::L2);
  early->add_sequence(a);
  EXPECT_NE(test::error_message([&] { early->check(); }).find("no published map"), std::string::npos);
  po.progress = nullptr;
  const PublishReport first = publish_index({&a}, po);
  EXPECT_TRUE(first.resumed);
  EXPECT_EQ(first.sequences_before, 0u);
  EXPECT_EQ(first.sequences_published, 1u);
  EXPECT_LT(first.records, 6u * a.rows());  // the 3 batches done were not sent again
  EXPECT_EQ(first.replicas_acked, 3u);

  // A client of map [a] gives exactly the in-process lsh candidates.
  auto redis_a = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + "," + params, FloatMetric::L2);
  auto lsh_a = make_candidate_index("lsh:" + params, FloatMetric::L2);
  redis_a->add_sequence(a);
  lsh_a->add_sequence(a);
  redis_a->check();
  for (std::size_t q = 0; q < qa.rows(); ++q) {
    expect_same(redis_a->search(qa, q, 10), lsh_a->search(qa, q, 10), "map a, query " + std::to_string(q));
    EXPECT_EQ(redis_a->last_search_cost(), lsh_a->last_search_cost());
  }

  // `map add`: publishing [a, b] sends only b.
  const PublishReport second = publish_index({&a, &b}, po);
  EXPECT_EQ(second.sequences_before, 1u);
  EXPECT_EQ(second.sequences_published, 1u);
  EXPECT_EQ(second.records, 6u * b.rows());
  const PublishReport again = publish_index({&a, &b}, po);
  EXPECT_EQ(again.sequences_published, 0u);
  EXPECT_EQ(again.records, 0u);

  // Map [a, b]: the same candidates as in-process, over both sequences; the client of [a]
  // still gives a's (the cluster now holds a map that extends its own).
  auto redis_ab = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + "," + params, FloatMetric::L2);
  auto lsh_ab = make_candidate_index("lsh:" + params, FloatMetric::L2);
  for (CandidateIndex* i : {redis_ab.get(), lsh_ab.get()}) i->add_sequence(a), i->add_sequence(b);
  redis_ab->check();
  std::size_t in_b = 0;
  for (const DescriptorMatrix* qs : {&qa, &qb})
    for (std::size_t q = 0; q < qs->rows(); ++q) {
      const auto want = lsh_ab->search(*qs, q, 10);
      expect_same(redis_ab->search(*qs, q, 10), want, "map a+b");
      in_b += want[0].frame.sequence == 1;
      expect_same(redis_a->search(*qs, q, 5), lsh_a->search(*qs, q, 5), "map a after b was added");
    }
  EXPECT_GE(in_b, 95u);  // the planted queries of b are found in b

  // Another map, other parameters, a longer map than published: refused, saying why.
  const DescriptorMatrix other = random_codes(12'000, 256, 9);
  auto wrong = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + "," + params, FloatMetric::L2);
  wrong->add_sequence(other);
  EXPECT_NE(test::error_message([&] { wrong->check(); }).find("another map ('town')"), std::string::npos);
  auto wrong_key = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + ",key=11", FloatMetric::L2);
  wrong_key->add_sequence(a);
  EXPECT_NE(test::error_message([&] { wrong_key->check(); }).find("key=10"), std::string::npos);
  auto longer = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + "," + params, FloatMetric::L2);
  longer->add_sequence(a), longer->add_sequence(b), longer->add_sequence(other);
  EXPECT_NE(test::error_message([&] { longer->check(); }).find("2 sequence(s)"), std::string::npos);
  EXPECT_NE(test::error_message([&] { publish_index({&other}, po); }).find("another map"),
            std::string::npos);

  // Float vectors (sign random projections), under another prefix of the same cluster.
  const DescriptorMatrix f = unit_vectors(5'000, 64, 5);
  DescriptorMatrix fq = DescriptorMatrix::floats(50, 64);
  std::mt19937_64 rng(6);
  std::normal_distribution<float> g(0, 0.3f / 8);
  for (std::size_t q = 0; q < fq.rows(); ++q) {
    const std::size_t r = rng() % f.rows();
    for (std::size_t d = 0; d < 64; ++d) fq.mutable_vec(q)[d] = f.vec(r)[d] + g(rng);
  }
  PublishOptions fo = po;
  fo.prefix = "floats";
  fo.lsh = LshParams{8, 8, 1, 5, 0};
  publish_index({&f}, fo);
  for (FloatMetric metric : {FloatMetric::L2, FloatMetric::Cosine}) {
    const std::string fp = "tables=8,key=8,probe=1,seed=5,scan=0";
    auto redis_f = make_candidate_index("redis:nodes=" + cluster.plus_nodes() + ",prefix=floats," + fp, metric);
    auto lsh_f = make_candidate_index("lsh:" + fp, metric);
    ExactScanIndex exact(metric);
    for (CandidateIndex* i : {redis_f.get(), lsh_f.get(), static_cast<CandidateIndex*>(&exact)})
      i->add_sequence(f);
    std::size_t hits = 0;
    for (std::size_t q = 0; q < fq.rows(); ++q) {
      const auto want = lsh_f->search(fq, q, 10);
      expect_same(redis_f->search(fq, q, 10), want, "floats");
      EXPECT_LT(redis_f->last_search_cost(), f.rows());  // hashed, not scanned
      hits += want[0].frame == exact.search(fq, q, 1)[0].frame;
    }
    EXPECT_GE(hits, 45u);
  }
}

// A master killed (kill -9) while queries stream in: every query is answered with the
// in-process candidates or "unavailable" (counted), never a wrong one; its replica takes
// over; the killed node restarted rejoins as a replica.
TEST(RedisIndex, MasterKilledDuringAStreamOfQueries) {
  START_CLUSTER(cluster);
  const DescriptorMatrix a = random_codes(20'000, 256, 11);
  const DescriptorMatrix q = planted(a, 300, 16, 12);
  PublishOptions po;
  po.nodes = redis::parse_node_list(cluster.nodes(), "test");
  po.lsh = LshParams{6, 11, 1, 1, 0};
  const PublishReport pub = publish_index({&a}, po);
  ASSERT_EQ(pub.replicas_acked, 3u);  // the replicas have every record before the kill
  LshIndex lsh(LshParams{6, 11, 1, 1, 0});
  lsh.add_sequence(a);
  std::vector<std::vector<Candidate>> want;
  for (std::size_t i = 0; i < q.rows(); ++i) want.push_back(lsh.search(q, i, 10));

  // Retry for 300 ms, then answer unavailable: fail-over takes longer (node timeout 1 s),
  // so both paths are taken.
  RedisIndex index(parse_redis_index_spec(parse_index_spec(
                       "redis:nodes=" + cluster.plus_nodes() +
                       ",tables=6,key=11,probe=1,seed=1,scan=0,timeout=500,retry=300")),
                   FloatMetric::L2);
  index.add_sequence(a);
  index.check();
  const std::string victim = index.masters().at(0);
  const std::string port = victim.substr(victim.rfind(':') + 1);
  std::size_t answered = 0, unavailable = 0, after_failover = 0, i = 0;
  bool killed = false;
  for (; i < 200'000 && after_failover < 200; ++i) {
    if (i == 100) {
      ASSERT_EQ(cluster.script("kill '" + cluster.dir() + "' " + port).code, 0);
      killed = true;
    }
    const std::size_t k = i % q.rows();
    try {
      const auto got = index.search(q, k, 10);
      ASSERT_EQ(got.size(), want[k].size());
      for (std::size_t r = 0; r < got.size(); ++r) {
        ASSERT_EQ(got[r].frame, want[k][r].frame) << "query " << i << " rank " << r;
        ASSERT_EQ(got[r].distance, want[k][r].distance) << "query " << i << " rank " << r;
      }
      ++answered;
      const auto m = index.masters();
      if (killed && std::find(m.begin(), m.end(), victim) == m.end()) ++after_failover;
    } catch (const IndexUnavailable& e) {
      ASSERT_TRUE(killed) << "unavailable before the kill: " << e.what();
      ++unavailable;
    }
  }
  ASSERT_EQ(after_failover, 200u) << "the replica never took over";
  EXPECT_EQ(answered + unavailable, i);
  EXPECT_EQ(unavailable, index.unavailable());
  const redis::ClusterStats stats = index.cluster_stats();
  EXPECT_GT(stats.retried_batches, 0u);  // the kill was seen
  EXPECT_GT(stats.slot_refreshes, 1u);
  EXPECT_EQ(index.masters().size(), 3u);
  std::printf("fail-over: %zu queries, %zu answered, %zu unavailable, %zu batches retried, "
              "%zu reconnects, %zu MOVED\n",
              i, answered, unavailable, stats.retried_batches, stats.reconnects, stats.moved);

  // The killed node comes back and rejoins as a replica; queries stay right.
  ASSERT_EQ(cluster.script("restart '" + cluster.dir() + "' " + port).code, 0);
  ASSERT_EQ(cluster.script("wait '" + cluster.dir() + "'").code, 0);
  const auto role = shell("redis-cli -p " + port + " info replication");
  EXPECT_NE(role.out.find("role:slave"), std::string::npos) << role.out;
  EXPECT_NE(role.out.find("master_link_status:up"), std::string::npos) << role.out;
  for (std::size_t j = 0; j < q.rows(); ++j) expect_same(index.search(q, j, 10), want[j], "after rejoin");
  EXPECT_EQ(index.unavailable(), unavailable);
}

// The command line: build-map, map publish, map add --redis (only the new sequence),
// localize through the cluster, and localize of another map refused.
TEST(RedisIndex, CommandLinePublishAddAndLocalize) {
  START_CLUSTER(cluster);
  test::TempDir dir;
  const DescriptorMatrix a = random_codes(5'000, 256, 31), b = random_codes(3'000, 256, 32);
  write_npy(dir.file("a.npy"), a);
  write_npy(dir.file("b.npy"), b);
  DescriptorMatrix q = DescriptorMatrix::binary(200, 256);
  for (std::size_t i = 0; i < q.rows(); ++i)
    for (std::size_t w = 0; w < 4; ++w) q.mutable_code(i)[w] = a.code(2000 + i)[w] ^ 0x0101010101010101ull;
  write_npy(dir.file("q.npy"), q);
  const std::string def = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";
  std::string config = test::slurp(def);
  const auto at = config.find("candidate_index: auto");
  ASSERT_NE(at, std::string::npos);
  config.replace(at, 21, "candidate_index: redis:nodes=" + cluster.plus_nodes() + ",tables=6,key=9,scan=0");
  {
    std::ofstream(dir.file("redis.yaml")) << config;
  }
  auto run = [&](const std::string& args) { return test::run_seqloc(args, dir); };
  auto r = run("build-map --external --config '" + def + "' --drive a=a.npy --correspondences none --out m");
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("localize --map m --query q.npy --config redis.yaml --out r.csv");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("no published map"), std::string::npos) << r.out;
  r = run("map publish m --redis " + cluster.nodes() + " --index lsh:tables=6,key=9");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sequences 0-0, 30000 records"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("replicas in sync: 3 of 3"), std::string::npos) << r.out;
  r = run("map add m --config '" + def + "' --drive b=b.npy --correspondences none --redis " +
          cluster.nodes() + " --index lsh:tables=6,key=9");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sequences 1-1, 18000 records"), std::string::npos) << r.out;
  r = run("localize --map m --query q.npy --config redis.yaml --out r.csv");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("200 queries: 200 matched"), std::string::npos) << r.out;
  EXPECT_NE(test::slurp(dir.file("r.csv")).find("\n0,a,2000,real"), std::string::npos);
  r = run("build-map --external --config '" + def + "' --drive b=b.npy --correspondences none --out other");
  ASSERT_EQ(r.code, 0) << r.out;
  r = run("localize --map other --query q.npy --config redis.yaml --out r.csv");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("the cluster holds another map ('m')"), std::string::npos) << r.out;
  r = run("map publish other --redis " + cluster.nodes() + " --index lsh:tables=6,key=9");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--replace"), std::string::npos) << r.out;
}

// The Localizer through the cluster: right answers; with the whole cluster gone, queries
// that ask for candidates are answered without them and counted, never an exception, and
// the tracking goes on.
TEST(RedisIndex, LocalizerGoesOnWithoutCandidatesWhileTheClusterIsDown) {
  START_CLUSTER(cluster);
  Map map(Describer(DescriptorConfig{}).spec());
  {
    SequenceParts parts;
    parts.name = "drive";
    parts.descriptors = random_codes(20'000, 256, 41);
    map.add_sequence(Sequence(std::move(parts)));
  }
  const DescriptorMatrix& drive = map.sequence(0).descriptors();
  PublishOptions po;
  po.nodes = redis::parse_node_list(cluster.nodes(), "test");
  po.lsh = LshParams{6, 12, 1, 1, 0};
  publish_index({&drive}, po);
  LocalizerConfig config;
  config.candidate_index = "redis:nodes=" + cluster.plus_nodes() + ",tables=6,key=12,retry=100,timeout=200";
  config.search.relocalization_interval = 1;  // candidates asked at every query:
  config.search.relocalization_confidence = 0;  // the fixed schedule, not the default gate
  config.search.non_match_cost = -1.0f;
  DescriptorMatrix q = DescriptorMatrix::binary(80, 256);
  std::mt19937_64 rng(42);
  for (std::size_t i = 0; i < q.rows(); ++i)
    for (int w = 0; w < 4; ++w)
      q.mutable_code(i)[w] = drive.code(7000 + i)[w] ^ (rng() & rng() & rng() & rng());
  Localizer loc(map, config);
  std::size_t right = 0, flagged = 0, asked = 0;
  for (std::size_t i = 0; i < q.rows(); ++i) {
    if (i == 40) {
      ASSERT_EQ(cluster.script("stop '" + cluster.dir() + "'").code, 0);
    }
    const LocalizeResult r = loc.localize(q, i);
    right += r.matched && r.match.frame == 7000 + i;
    flagged += r.index_unavailable;
    asked += i >= 40 && r.candidates_searched;
    if (i < 40) {
      EXPECT_FALSE(r.index_unavailable) << i;
    }
  }
  EXPECT_GT(asked, 0u);
  EXPECT_EQ(flagged, asked);  // every search after the stop, and none before
  EXPECT_EQ(loc.index_unavailable(), flagged);
  EXPECT_GE(right, 75u);  // tracking needs no candidates once it has the place
}

#endif

}  // namespace
}  // namespace seqloc
