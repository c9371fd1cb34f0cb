// `seqloc bench redis`: the relocalization index in a Redis Cluster (hashing/redis/) on a
// local cluster of 3 masters and 3 replicas (scripts/redis-cluster.sh, started and
// stopped by the suite, or --redis NODES), against the in-process lsh index and the exact
// scan in the same run, at 10^6 and 10^7 frames of 256-bit codes (--frames): upload rate,
// Redis memory per frame (INFO memory of the masters; the replicas hold as much again),
// query p50 / p99 and queries per second with 1, 8 and 32 concurrent clients (--clients;
// each client a thread with its own connections), recall@10 of the exact nearest neighbour
// with planted queries as in `bench hashing`, and whether every answer equals the
// in-process lsh index's. Too slow for CI (minutes and gigabytes at 10^7).
#ifdef SEQLOC_HAVE_REDIS
#include <CLI/CLI.hpp>
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <random>
#include <sstream>
#include <thread>

#include "bench/bench_harness.hpp"
#include "bench/bench_worlds.hpp"
#include "hashing/candidate_index.hpp"
#include "hashing/index_spec.hpp"
#include "hashing/lsh_index.hpp"
#include "hashing/redis/cluster.hpp"
#include "hashing/redis/index.hpp"
#include "hashing/redis/publish.hpp"
#include "io/error.hpp"

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;
double us_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

struct RedisBenchOptions {
  std::string frames = "1M,10M";
  std::string clients = "1,8,32";
  std::string redis;  // empty: start a local cluster
  std::size_t queries = 4000;  // per client count, split over the clients (at least 100 each)
  bool failover = true;
  std::string params;  // "tables=T,key=K,probe=P" for every size instead of params_for()
};

std::vector<std::size_t> parse_list(const std::string& text) {
  std::vector<std::size_t> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    double mult = 1;
    if (!item.empty() && (item.back() == 'k' || item.back() == 'K')) mult = 1e3, item.pop_back();
    if (!item.empty() && (item.back() == 'm' || item.back() == 'M')) mult = 1e6, item.pop_back();
    if (item.empty() || item.find_first_not_of("0123456789.") != std::string::npos)
      throw Error("bench redis: '" + text + "' is not a list of numbers (k and M allowed)");
    out.push_back(static_cast<std::size_t>(std::stod(item) * mult));
  }
  return out;
}

std::string size_name(std::size_t n) {
  if (n % 1'000'000 == 0) return std::to_string(n / 1'000'000) + "M";
  if (n % 1000 == 0) return std::to_string(n / 1000) + "k";
  return std::to_string(n);
}

// tables and key per size: key about log2(frames) - 0..3, 6-8 tables (recall >= 0.95 with
// 16 of 256 bits flipped; fewer tables at 10^7 to keep Redis within this machine).
LshParams params_for(std::size_t frames) {
  LshParams p;
  p.probe = 1;
  p.seed = 1;
  p.scan = 0;
  p.key = 20;
  p.tables = frames > 3'000'000 ? 6 : 8;
  if (frames < 300'000) p.key = 16;
  return p;
}

std::string shell(const std::string& cmd, int* code) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) throw Error("bench redis: cannot run " + cmd);
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  *code = WEXITSTATUS(status);
  return out;
}

// The local cluster the suite starts when no --redis is given.
class BenchCluster {
 public:
  explicit BenchCluster(std::string nodes) : nodes_(std::move(nodes)) {
    if (!nodes_.empty()) return;
    dir_ = (std::filesystem::temp_directory_path() /
            ("seqloc-bench-redis-" + std::to_string(std::random_device{}())))
               .string();
    int code = 0;
    const std::string out = shell(script() + " start '" + dir_ + "'", &code);
    if (code != 0) throw Error("bench redis: " + script() + " start failed: " + out);
    const auto last = out.find_last_not_of('\n');
    const auto nl = out.rfind('\n', last);
    nodes_ = out.substr(nl == std::string::npos ? 0 : nl + 1,
                        last - (nl == std::string::npos ? 0 : nl + 1) + 1);
  }
  ~BenchCluster() {
    if (dir_.empty()) return;
    int code = 0;
    shell(script() + " stop '" + dir_ + "'", &code);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  const std::string& nodes() const { return nodes_; }
  bool own() const { return !dir_.empty(); }
  // kill, restart, wait (scripts/redis-cluster.sh) on the cluster the suite started.
  void drill(const std::string& what) const {
    int code = 0;
    const std::string out = shell(script() + " " + what.substr(0, what.find(' ')) + " '" + dir_ +
                                      "'" + (what.find(' ') == std::string::npos ? "" : what.substr(what.find(' '))),
                                  &code);
    if (code != 0) throw Error("bench redis: redis-cluster.sh " + what + ": " + out);
  }

 private:
  static std::string script() { return std::string("'") + SEQLOC_SOURCE_DIR + "/scripts/redis-cluster.sh'"; }
  std::string nodes_, dir_;
};

std::shared_ptr<BenchCluster>& bench_cluster() {
  static std::shared_ptr<BenchCluster> c;
  return c;
}

// Bytes the masters hold for data: used_memory less the replication backlog and the
// client buffers (which grow with the upload and are not the index's).
double used_memory(redis::Cluster& c) {
  double total = 0;
  auto field = [](const std::string& info, const char* name) {
    const auto at = info.find(std::string("\n") + name + ":");
    return at == std::string::npos ? 0.0 : std::stod(info.substr(at + std::strlen(name) + 2));
  };
  for (const redis::Reply& r : c.run_on_masters({"INFO", "memory"})) {
    const std::string info = "\n" + r.str;
    total += field(info, "used_memory") - field(info, "mem_replication_backlog") -
             field(info, "mem_clients_slaves") - field(info, "mem_clients_normal");
  }
  return total;
}

// FLUSHALL ASYNC on every master, then until the background frees are done: a blocking
// FLUSHALL of 10^7 frames' buckets takes longer than the node timeout, and the replica
// would be promoted with the old data.
void flush_cluster(redis::Cluster& c) {
  for (const auto& r : c.run_on_masters({"FLUSHALL", "ASYNC"}))
    if (r.is_error()) throw Error("bench redis: FLUSHALL ASYNC: " + r.str);
  for (int i = 0; i < 6000; ++i) {
    bool done = true;
    for (const redis::Reply& r : c.run_on_masters({"INFO", "memory"}))
      done = done && r.str.find("lazyfree_pending_objects:0\r") != std::string::npos;
    for (const redis::Reply& r : c.run_on_masters({"DBSIZE"})) done = done && r.integer == 0;
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw Error("bench redis: the cluster still frees memory after 5 minutes");
}

void redis_case(benchmark::State& state, std::size_t frames, const RedisBenchOptions& opt) {
  const std::vector<std::size_t> clients = parse_list(opt.clients);
  const std::string nodes = bench_cluster()->nodes();
  const std::vector<std::string> node_list = redis::parse_node_list(nodes, "--redis");
  LshParams lp = params_for(frames);
  if (!opt.params.empty()) {
    const IndexSpec spec = parse_index_spec("lsh:" + opt.params);
    spec.allow_only({"tables", "key", "probe", "seed"});
    lp.tables = static_cast<std::uint32_t>(spec.get("tables", lp.tables, 1, 64));
    lp.key = static_cast<std::uint32_t>(spec.get("key", lp.key, 1, 24));
    lp.probe = static_cast<std::uint32_t>(spec.get("probe", lp.probe, 0, 2));
    lp.seed = spec.get("seed", lp.seed, 0, ~std::uint64_t{0});
  }
  for (auto _ : state) {
    // The map and planted queries of `bench hashing`: about 16 of 256 bits flipped.
    std::mt19937_64 rng(7);
    DescriptorMatrix map = DescriptorMatrix::binary(frames, 256);
    fill_random_codes(map, rng);
    const std::size_t nq = 1000, n_exact = 300;
    DescriptorMatrix queries = DescriptorMatrix::binary(nq, 256);
    for (std::size_t q = 0; q < nq; ++q) flip_bits(map.code(rng() % frames), queries.mutable_code(q), 4, 4, rng);

    // In-process: the exact scan and the lsh index, one client.
    ExactScanIndex exact;
    exact.add_sequence(map);
    std::vector<FrameRef> nearest(n_exact);
    std::vector<double> exact_us;
    for (std::size_t q = 0; q < n_exact; ++q) {
      const auto t0 = Clock::now();
      nearest[q] = exact.search(queries, q, 1).at(0).frame;
      exact_us.push_back(us_since(t0));
    }
    std::vector<std::vector<Candidate>> want(nq);
    std::vector<double> lsh_us;
    double lsh_build_s = 0;
    {
      LshIndex lsh(lp);
      lsh.add_sequence(map);
      auto t0 = Clock::now();
      lsh.build();
      lsh_build_s = us_since(t0) / 1e6;
      for (std::size_t q = 0; q < nq; ++q) {
        t0 = Clock::now();
        want[q] = lsh.search(queries, q, 10);
        lsh_us.push_back(us_since(t0));
      }
    }
    std::size_t lsh_hits = 0;
    for (std::size_t q = 0; q < n_exact; ++q)
      lsh_hits += std::any_of(want[q].begin(), want[q].end(),
                              [&](const Candidate& c) { return c.frame == nearest[q]; });

    // Upload (the cluster emptied first), memory before and after.
    redis::ClusterOptions co;
    co.seeds = node_list;
    co.timeout_ms = 300'000;  // FLUSHALL of 10^7 frames' buckets takes a while
    redis::Cluster admin(co);
    flush_cluster(admin);
    const double mem0 = used_memory(admin);
    PublishOptions po;
    po.nodes = node_list;
    po.lsh = lp;
    po.map_name = "bench " + size_name(frames);
    po.timeout_ms = 60'000;
    const PublishReport pub = publish_index({&map}, po);
    const double mem1 = used_memory(admin);

    // Clients: threads with their own index (own connections), started together.
    RedisIndexParams rp;
    rp.lsh = lp;
    rp.nodes = node_list;
    state.counters["frames"] = static_cast<double>(frames);
    for (const std::size_t c : clients) {
      const std::size_t per = std::max<std::size_t>(100, opt.queries / c);
      std::vector<std::vector<double>> us(c);
      std::vector<std::size_t> mismatch(c, 0), hits(c, 0), checked(c, 0), unavailable(c, 0);
      std::atomic<std::size_t> ready{0};
      std::atomic<bool> go{false};
      std::vector<std::thread> threads;
      std::vector<std::string> errors(c);
      Clock::time_point start;
      for (std::size_t t = 0; t < c; ++t)
        threads.emplace_back([&, t] {
          try {
            RedisIndex index(rp, FloatMetric::L2);
            index.add_sequence(map);
            index.check();
            ++ready;
            while (!go.load()) std::this_thread::yield();
            for (std::size_t j = 0; j < per; ++j) {
              const std::size_t q = (t * per + j) % nq;
              const auto t0 = Clock::now();
              std::vector<Candidate> got;
              try {
                got = index.search(queries, q, 10);
              } catch (const IndexUnavailable&) {
                ++unavailable[t];
                continue;
              }
              us[t].push_back(us_since(t0));
              bool same = got.size() == want[q].size();
              for (std::size_t r = 0; same && r < got.size(); ++r)
                same = got[r].frame == want[q][r].frame && got[r].distance == want[q][r].distance;
              mismatch[t] += !same;
              if (q < n_exact) {
                ++checked[t];
                hits[t] += std::any_of(got.begin(), got.end(),
                                       [&](const Candidate& cand) { return cand.frame == nearest[q]; });
              }
            }
          } catch (const std::exception& e) {
            errors[t] = e.what();
            ++ready;
          }
        });
      while (ready.load() < c) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      start = Clock::now();
      go = true;
      for (auto& th : threads) th.join();
      const double wall_s = us_since(start) / 1e6;
      for (const auto& e : errors)
        if (!e.empty()) throw Error("bench redis: a client failed: " + e);
      std::vector<double> all;
      std::size_t mis = 0, hit = 0, chk = 0, una = 0;
      for (std::size_t t = 0; t < c; ++t) {
        all.insert(all.end(), us[t].begin(), us[t].end());
        mis += mismatch[t], hit += hits[t], chk += checked[t], una += unavailable[t];
      }
      const Percentiles p = percentiles(all);
      const std::string k = "c" + std::to_string(c) + "_";
      state.counters[k + "p50_us"] = p.median;
      state.counters[k + "p99_us"] = p.p99;
      state.counters[k + "qps"] = static_cast<double>(all.size()) / wall_s;
      state.counters[k + "mismatches"] = static_cast<double>(mis);
      state.counters[k + "unavailable"] = static_cast<double>(una);
      state.counters[k + "recall10"] = chk ? static_cast<double>(hit) / static_cast<double>(chk) : 0;
    }
    const Percentiles pe = percentiles(exact_us), pl = percentiles(lsh_us);
    state.SetIterationTime(pl.median / 1e6);
    state.counters["exact_p50_us"] = pe.median;
    state.counters["exact_p99_us"] = pe.p99;
    state.counters["lsh_p50_us"] = pl.median;
    state.counters["lsh_p99_us"] = pl.p99;
    state.counters["lsh_build_s"] = lsh_build_s;
    state.counters["lsh_recall10"] = static_cast<double>(lsh_hits) / static_cast<double>(n_exact);
    state.counters["upload_s"] = pub.seconds;
    state.counters["upload_frames_per_s"] = static_cast<double>(frames) / pub.seconds;
    state.counters["upload_MB_per_s"] = pub.bytes / 1e6 / pub.seconds;
    state.counters["records"] = static_cast<double>(pub.records);
    state.counters["redis_MB"] = (mem1 - mem0) / 1e6;
    state.counters["redis_bytes_per_frame"] = (mem1 - mem0) / static_cast<double>(frames);
    state.counters["record_bytes_per_frame"] = pub.bytes / static_cast<double>(frames);
    state.counters["replicas_acked"] = static_cast<double>(pub.replicas_acked);
    state.SetLabel("tables=" + std::to_string(lp.tables) + ",key=" + std::to_string(lp.key) +
                   ",probe=" + std::to_string(lp.probe));
    // Empty the cluster for the next size (and the machine's memory).
    flush_cluster(admin);
  }
}

// A master killed with kill -9 while one client streams queries (100k frames): with the
// default retry budget (10 s) every query is answered, the ones during the fail-over late;
// the outage window is the time from the kill to the first answer that needed the
// promoted replica... measured as the longest query and the span of slow queries. Then
// again with retry=200 ms, counting the queries answered "unavailable". The killed node is
// restarted and rejoins between the two drills and after them.
void failover_case(benchmark::State& state) {
  const std::shared_ptr<BenchCluster> cluster = bench_cluster();
  if (!cluster->own()) {
    state.SkipWithError("--redis given: the fail-over drill needs the suite's own cluster");
    return;
  }
  const std::vector<std::string> node_list = redis::parse_node_list(cluster->nodes(), "--redis");
  for (auto _ : state) {
    std::mt19937_64 rng(9);
    const std::size_t frames = 100'000, nq = 500;
    DescriptorMatrix map = DescriptorMatrix::binary(frames, 256);
    fill_random_codes(map, rng);
    DescriptorMatrix queries = DescriptorMatrix::binary(nq, 256);
    for (std::size_t q = 0; q < nq; ++q) flip_bits(map.code(rng() % frames), queries.mutable_code(q), 4, 4, rng);
    LshParams lp = params_for(frames);
    LshIndex lsh(lp);
    lsh.add_sequence(map);
    std::vector<std::vector<Candidate>> want(nq);
    for (std::size_t q = 0; q < nq; ++q) want[q] = lsh.search(queries, q, 10);
    PublishOptions po;
    po.nodes = node_list;
    po.lsh = lp;
    po.replace = true;
    po.map_name = "failover drill";
    publish_index({&map}, po);
    for (const int retry : {10000, 200}) {
      RedisIndexParams rp;
      rp.lsh = lp;
      rp.nodes = node_list;
      rp.retry_ms = retry;
      rp.timeout_ms = 1000;
      RedisIndex index(rp, FloatMetric::L2);
      index.add_sequence(map);
      index.check();
      const std::string victim = index.masters().at(0);
      std::size_t answered = 0, wrong = 0, unavailable = 0, after = 0, i = 0;
      double longest_ms = 0;
      Clock::time_point kill_at, last_bad;
      bool killed = false, bad_seen = false;
      for (; i < 1'000'000 && after < 500; ++i) {
        if (i == 200) {
          cluster->drill("kill " + victim.substr(victim.rfind(':') + 1));
          kill_at = Clock::now();
          killed = true;
        }
        const std::size_t q = i % nq;
        const auto t0 = Clock::now();
        try {
          const auto got = index.search(queries, q, 10);
          const double ms = us_since(t0) / 1e3;
          bool same = got.size() == want[q].size();
          for (std::size_t r = 0; same && r < got.size(); ++r) same = got[r].frame == want[q][r].frame;
          wrong += !same;
          ++answered;
          if (killed && ms > 50) bad_seen = true, last_bad = Clock::now();
          longest_ms = std::max(longest_ms, killed ? ms : 0.0);
          const auto m = index.masters();
          if (killed && std::find(m.begin(), m.end(), victim) == m.end()) ++after;
        } catch (const IndexUnavailable&) {
          ++unavailable;
          bad_seen = true;
          last_bad = Clock::now();
        }
      }
      const std::string k = retry == 10000 ? "retry10s_" : "retry200ms_";
      state.counters[k + "queries"] = static_cast<double>(i);
      state.counters[k + "answered"] = static_cast<double>(answered);
      state.counters[k + "wrong"] = static_cast<double>(wrong);
      state.counters[k + "unavailable"] = static_cast<double>(unavailable);
      state.counters[k + "longest_ms"] = longest_ms;
      state.counters[k + "outage_ms"] =
          bad_seen ? std::chrono::duration<double, std::milli>(last_bad - kill_at).count() : 0.0;
      state.counters[k + "retried_batches"] = static_cast<double>(index.cluster_stats().retried_batches);
      cluster->drill("restart " + victim.substr(victim.rfind(':') + 1));
      cluster->drill("wait");
    }
    state.SetIterationTime(1e-6);
  }
}

void redis_summary(const RedisBenchOptions& opt, const Results& r, std::ostream& os) {
  const auto sizes = parse_list(opt.frames);
  const auto clients = parse_list(opt.clients);
  char line[400];
  os << "\nRelocalization on a local Redis Cluster (3 masters + 3 replicas) vs in-process, "
        "256-bit codes, k = 10\n";
  for (const std::size_t n : sizes) {
    const Measurement* m = r.find("redis_" + size_name(n));
    if (!m) continue;
    auto v = [&](const std::string& k) {
      const auto it = m->counters.find(k);
      return it == m->counters.end() ? 0.0 : it->second;
    };
    std::snprintf(line, sizeof line,
                  "  %s frames (%s): upload %.1f s = %.0f frames/s, %.1f MB/s; Redis %.0f MB on the "
                  "masters = %.0f bytes a frame (records %.0f), x2 with replicas\n",
                  size_name(n).c_str(), m->label.c_str(), v("upload_s"), v("upload_frames_per_s"),
                  v("upload_MB_per_s"), v("redis_MB"), v("redis_bytes_per_frame"),
                  v("record_bytes_per_frame"));
    os << line;
    std::snprintf(line, sizeof line, "    %-22s %10s %10s %10s %10s %10s\n", "", "p50 us", "p99 us",
                  "QPS", "R@10", "differ");
    os << line;
    std::snprintf(line, sizeof line, "    %-22s %10.1f %10.1f %10.0f %10s %10s\n", "exact scan, 1 client",
                  v("exact_p50_us"), v("exact_p99_us"), 1e6 / std::max(1e-9, v("exact_p50_us")), "1", "-");
    os << line;
    std::snprintf(line, sizeof line, "    %-22s %10.1f %10.1f %10.0f %10.3f %10s\n", "lsh in-process, 1",
                  v("lsh_p50_us"), v("lsh_p99_us"), 1e6 / std::max(1e-9, v("lsh_p50_us")),
                  v("lsh_recall10"), "-");
    os << line;
    for (const std::size_t c : clients) {
      const std::string k = "c" + std::to_string(c) + "_";
      std::snprintf(line, sizeof line, "    %-22s %10.1f %10.1f %10.0f %10.3f %10.0f\n",
                    ("redis, " + std::to_string(c) + " clients").c_str(), v(k + "p50_us"),
                    v(k + "p99_us"), v(k + "qps"), v(k + "recall10"), v(k + "mismatches"));
      os << line;
    }
  }
  if (const Measurement* m = r.find("redis_failover")) {
    auto v = [&](const std::string& k) {
      const auto it = m->counters.find(k);
      return it == m->counters.end() ? 0.0 : it->second;
    };
    for (const char* k : {"retry10s_", "retry200ms_"}) {
      std::snprintf(line, sizeof line,
                    "  fail-over drill (100k frames, a master killed -9, retry %s): %.0f queries, "
                    "%.0f answered (%.0f wrong), %.0f unavailable; outage %.0f ms after the kill, "
                    "longest query %.0f ms, %.0f batches retried\n",
                    std::string(k) == "retry10s_" ? "10 s" : "200 ms", v(std::string(k) + "queries"),
                    v(std::string(k) + "answered"), v(std::string(k) + "wrong"),
                    v(std::string(k) + "unavailable"), v(std::string(k) + "outage_ms"),
                    v(std::string(k) + "longest_ms"), v(std::string(k) + "retried_batches"));
      os << line;
    }
  }
  os << "  (QPS of the in-process rows: 1 / p50 of one client. differ: answers not identical to "
        "the in-process lsh index's. R@10: the exact nearest among the first 10.)\n";
}

BenchSuite make_redis_suite() {
  auto opts = std::make_shared<RedisBenchOptions>();
  BenchSuite s;
  s.name = "redis";
  s.description =
      "The relocalization index in a local Redis Cluster vs in-process LSH and the exact scan: "
      "upload, memory, p50/p99 and QPS with concurrent clients (minutes; not for CI)";
  s.add_options = [opts](CLI::App& sub) {
    sub.add_option("--frames", opts->frames, "Map sizes, comma-separated, k and M allowed (default 1M,10M)");
    sub.add_option("--clients", opts->clients, "Concurrent client counts (default 1,8,32)");
    sub.add_option("--redis", opts->redis,
                   "An existing cluster's nodes HOST:PORT[,...] (default: start one with "
                   "scripts/redis-cluster.sh); it is emptied (FLUSHALL)");
    sub.add_option("--queries", opts->queries, "Queries per client count (default 4000)");
    sub.add_option("--params", opts->params,
                   "LSH parameters for every size, e.g. tables=12,key=16,probe=0 (default: "
                   "tables=8,key=20,probe=1 at 1M, tables=6,key=20,probe=1 at 10M)");
    sub.add_flag("!--no-failover", opts->failover, "Skip the fail-over drill (kill -9 of a master)");
  };
  s.register_benchmarks = [opts] {
    bench_cluster() = std::make_shared<BenchCluster>(opts->redis);
    for (const std::size_t n : parse_list(opts->frames))
      benchmark::RegisterBenchmark(("redis_" + size_name(n)).c_str(),
                                   [n, opts](benchmark::State& st) { redis_case(st, n, *opts); })
          ->Iterations(1)
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
    if (opts->failover)
      benchmark::RegisterBenchmark("redis_failover", failover_case)
          ->Iterations(1)
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
  };
  s.summary = [opts](const Results& r, std::ostream& os) {
    redis_summary(*opts, r, os);
    bench_cluster().reset();  // stop the cluster the suite started
  };
  using K = Target::Kind;
  s.targets = {
      {"redis p99 at 10M frames, 8 clients", K::AtMost, "redis_10M", "c8_p99_us", 5000.0, "us"},
      {"redis recall@10 at 10M frames, 8 clients", K::AtLeast, "redis_10M", "c8_recall10", 0.95, ""},
      {"redis answers differing from in-process lsh, 10M, 8 clients", K::AtMost, "redis_10M",
       "c8_mismatches", 0.0, ""},
      {"fail-over: wrong answers (retry 10 s)", K::AtMost, "redis_failover", "retry10s_wrong", 0.0, ""},
      {"fail-over: queries unavailable (retry 10 s)", K::AtMost, "redis_failover", "retry10s_unavailable", 0.0, ""},
      {"fail-over: wrong answers (retry 200 ms)", K::AtMost, "redis_failover", "retry200ms_wrong", 0.0, ""},
      {"redis p99 at 1M frames, 8 clients", K::AtMost, "redis_1M", "c8_p99_us", 5000.0, "us"},
      {"redis recall@10 at 1M frames, 1 client", K::AtLeast, "redis_1M", "c1_recall10", 0.95, ""},
      {"redis answers differing from in-process lsh, 1M, 1 client", K::AtMost, "redis_1M",
       "c1_mismatches", 0.0, ""},
  };
  return s;
}

const RegisterBenchSuite redis_suite(make_redis_suite);

}  // namespace
}  // namespace seqloc::app
#endif
