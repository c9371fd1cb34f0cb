// `seqloc bench scaling`: how the online search scales with the map. Synthetic maps of 1k,
// 10k, 100k and 1M frames (--sizes), of binary 256-bit codes (as LDB gives) and of unit
// float vectors of 256 dims (as NetVLAD after PCA gives), and a query stream that drives
// along each map with noise (bench/bench_worlds.hpp). Per map size and kind, in one run:
//   - the graph search while tracking: time per query of Localizer::localize (median, p95,
//     p99) over the stream's queries that asked the candidate index nothing, and the
//     accuracy over the whole stream: of the online answers (within 2 frames of the truth)
//     and of the final path (within 1 and 2);
//   - relocalization: one candidate index query (the k nearest frames, as the Localizer
//     asks when lost) with the exact scan and with the approximate index (LSH for binary
//     codes, kd-trees for floats), its time and whether the true place is among the k;
//   - the shipped config (candidates every 2 queries, candidate_index auto): the mean
//     and p99 time over all queries and the final-path accuracy;
//   - the exhaustive search (FI of paper 001: every frame costed, the nearest taken), its
//     time per query and accuracy;
//   - memory: map bytes per frame, the approximate index, resident memory growth while
//     building and over the stream, and the peak.
//   - float kinds of other sizes (float512, float4096: NetVLAD-sized vectors), and for every
//     case the shipped config as shipped (candidate_index auto, whatever it chose; the index
//     asked only when the search is unsure, relocalization_confidence 0.9), the same with the
//     exact scan (the accuracy the index must keep) and on the fixed schedule
//     (relocalization_confidence 0: candidates every 2 queries): time per query, accuracy
//     and the share of queries that asked the index.
// Ratios against the exhaustive search come from the same run. Every case runs once (one
// Google Benchmark iteration); the times are per-query wall-clock percentiles measured
// inside it (on a loaded machine a p99 of a query longer than ~0.1 ms includes preemption).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench/bench_harness.hpp"
#include "bench/bench_worlds.hpp"
#include "engine/localizer.hpp"
#include "engine/localizer_config.hpp"
#include "features/distance.hpp"
#include "features/pq.hpp"
#include "hashing/auto_index.hpp"
#include "hashing/candidate_index.hpp"
#include "io/error.hpp"

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;
double us_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

constexpr std::size_t kDims = 256;             // bits of a binary code, floats of a vector
                                               // (float512 / float4096: other sizes)
constexpr std::size_t kMinFrames = 100;        // smaller maps leave no room for the stream
constexpr std::size_t kMaxFrames = 2'000'000;  // 2M floats of 256 dims: 2 GB of descriptors
constexpr double kMaxMapBytes = 8.2e9;  // map descriptors a case may hold (24 GB machine):
                                        // 10^6 x 4096 float16 (8.19 GB) and no more
constexpr std::size_t kCandidates = 10;        // the shipped relocalization_candidates
constexpr int kFlipAnds = 3;                   // binary queries: each bit flipped with p = 1/8
constexpr float kFloatNoise = 0.3f;            // float queries: noise of 0.3 of the norm
constexpr double kScanBytes = 4e9;             // descriptor bytes the exact scans read per case
constexpr std::size_t kMinScans = 8, kMaxScans = 2000;  // queries timed for the scans
constexpr std::size_t kApproxQueries = 500;             // queries timed for the approximate index
constexpr std::size_t kAccurate = 2;                    // frames from the truth an answer may be

struct ScalingOptions {
  std::string sizes = "1k,10k,100k,1M";
  std::string kinds = "binary,float";
  std::size_t queries = 20'000;
  std::string config;  // the "shipped" localizer's config file; empty = the built-in defaults
  std::string times;   // --times: a CSV of the shipped run's queries; empty = none
};

// "1000", "10k", "1M" -> frames; throws naming the token.
std::size_t parse_size(const std::string& token) {
  std::size_t digits = 0;
  while (digits < token.size() && token[digits] >= '0' && token[digits] <= '9') ++digits;
  const std::string suffix = token.substr(digits);
  std::size_t scale = 1;
  if (suffix == "k" || suffix == "K")
    scale = 1'000;
  else if (suffix == "M" || suffix == "m")
    scale = 1'000'000;
  else if (!suffix.empty())
    digits = 0;
  if (digits == 0 || digits > 9)
    throw Error("'" + token +
                "' is not a frame count (a whole number, optionally with k or M, e.g. "
                "1000,10k,1M)");
  const std::size_t frames = std::stoull(token.substr(0, digits)) * scale;
  if (frames < kMinFrames || frames > kMaxFrames)
    throw Error(token + " frames is out of range (" + std::to_string(kMinFrames) + " to " +
                std::to_string(kMaxFrames) + ")");
  return frames;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item, ',')) {
    const auto first = item.find_first_not_of(" \t");
    const auto last = item.find_last_not_of(" \t");
    out.push_back(first == std::string::npos ? "" : item.substr(first, last - first + 1));
  }
  if (!text.empty() && text.back() == ',') out.push_back("");
  return out;
}

std::vector<std::size_t> parse_sizes(const std::string& text) {
  std::vector<std::size_t> sizes;
  for (const std::string& token : split_list(text)) sizes.push_back(parse_size(token));
  if (sizes.empty()) throw Error("no frame counts given (e.g. 1000,10k,1M)");
  std::sort(sizes.begin(), sizes.end());
  sizes.erase(std::unique(sizes.begin(), sizes.end()), sizes.end());
  return sizes;
}

struct KindDims {
  DescriptorKind kind;
  std::size_t dims;
  bool float16 = false;  // float maps stored as float16 (build-map --float16)
  std::size_t pq = 0;    // or as PQ codes of this many bytes (build-map --pq)
  bool operator==(const KindDims& o) const {
    return kind == o.kind && dims == o.dims && float16 == o.float16 && pq == o.pq;
  }
};

std::vector<KindDims> parse_kinds(const std::string& text) {
  std::vector<KindDims> kinds;
  for (const std::string& token : split_list(text)) {
    KindDims k{DescriptorKind::Float, kDims};
    std::string t = token;
    const std::string half = "-f16";
    if (const auto at = t.find("-pq"); at != std::string::npos && t.rfind("float", 0) == 0 &&
                                       at + 3 < t.size() &&
                                       t.find_first_not_of("0123456789", at + 3) == std::string::npos) {
      k.pq = std::stoul(t.substr(at + 3));
      t.resize(at);
    }
    if (t.size() > half.size() && t.compare(t.size() - half.size(), half.size(), half) == 0 &&
        t.rfind("float", 0) == 0) {
      k.float16 = true;
      t.resize(t.size() - half.size());
    }
    if (t == "binary")
      k.kind = DescriptorKind::Binary;
    else if (t == "float" || t == "float256")
      k.dims = kDims;
    else if (t == "float512")
      k.dims = 512;
    else if (t == "float4096")
      k.dims = 4096;
    else
      throw Error("'" + token +
                  "' is not a descriptor kind (binary, float = float256, float512, float4096; "
                  "a float kind with -f16 stored as float16, e.g. float4096-f16, or with -pqM as "
                  "PQ codes of M bytes, e.g. float4096-pq128)");
    if (k.pq > 0 && (k.float16 || k.pq > k.dims || k.dims % k.pq != 0))
      throw Error("'" + token + "': PQ codes need a byte count that divides the dimension " +
                  std::to_string(k.dims) + " (and no -f16)");
    if (std::find(kinds.begin(), kinds.end(), k) == kinds.end()) kinds.push_back(k);
  }
  if (kinds.empty()) throw Error("no descriptor kinds given (binary, float)");
  return kinds;
}

// A CLI11 check that runs one of the parsers above: its message, or "" when the value is good.
template <typename Parse>
CLI::Validator parses_with(Parse parse, const char* name) {
  return CLI::Validator(
      [parse](std::string& value) {
        try {
          parse(value);
        } catch (const Error& e) {
          return std::string(e.what());
        }
        return std::string();
      },
      name);
}

std::string size_label(std::size_t frames) {
  if (frames % 1'000'000 == 0) return std::to_string(frames / 1'000'000) + "M";
  if (frames % 1'000 == 0) return std::to_string(frames / 1'000) + "k";
  return std::to_string(frames);
}
std::string kind_label(DescriptorKind kind, std::size_t dims = kDims, bool float16 = false,
                       std::size_t pq = 0) {
  return kind == DescriptorKind::Binary
             ? "binary256"
             : "float" + std::to_string(dims) + (float16 ? "-f16" : "") +
                   (pq > 0 ? "-pq" + std::to_string(pq) : "");
}
std::string case_name(DescriptorKind kind, std::size_t frames, std::size_t dims = kDims,
                      bool float16 = false, std::size_t pq = 0) {
  return "scaling/" + kind_label(kind, dims, float16, pq) + "/" + size_label(frames);
}

// The approximate candidate index of a kind and size: LSH keys grow with the map (the
// settings `bench hashing` measured at 10k, 100k, 1M), kd-trees as configs/default.yaml
// documents them.
std::string approx_spec(DescriptorKind kind, std::size_t frames) {
  if (kind == DescriptorKind::Float) return "kdtree:trees=4,checks=256";
  if (frames <= 3'000) return "lsh:tables=6,key=6,probe=1";
  if (frames <= 30'000) return "lsh:tables=6,key=9,probe=1";
  if (frames <= 300'000) return "lsh:tables=6,key=13,probe=1";
  return "lsh:tables=8,key=20,probe=1";
}

// `count` query rows spread evenly over a stream of `queries`.
std::vector<std::size_t> spread(std::size_t count, std::size_t queries) {
  count = std::min(count, queries);
  std::vector<std::size_t> rows(count);
  for (std::size_t i = 0; i < count; ++i) rows[i] = i * queries / count;
  return rows;
}

// The nearest map frame by the kernels (Hamming or L2, the first on ties) and the distances.
std::size_t exhaustive_nearest(const DescriptorMatrix& refs, const DescriptorMatrix& queries,
                               std::size_t row, std::vector<std::uint32_t>& bits,
                               std::vector<float>& dist) {
  if (refs.is_binary()) {
    hamming_one_to_many(queries.code(row), refs, bits.data());
    return static_cast<std::size_t>(std::min_element(bits.begin(), bits.end()) - bits.begin());
  }
  float_one_to_many(queries.vec(row), refs, dist.data(), FloatMetric::L2);
  return static_cast<std::size_t>(std::min_element(dist.begin(), dist.end()) - dist.begin());
}

// One pass of a Localizer over the whole stream: time per query (all, and those that asked
// the candidate index nothing), online and final-path accuracy, resident memory.
struct StreamRun {
  std::vector<double> all_us, tracking_us;  // all_us: every query but the first
  // Per query (the first included): time, whether it asked the index, cost evaluations
  // (all, and the candidate index's), a right online answer.
  struct Query {
    double us = 0;
    bool asked = false, right = false;
    std::size_t evaluations = 0, candidate_evaluations = 0;
  };
  std::vector<Query> per_query;
  double setup_us = 0;  // the Localizer's construction: the candidate index is built there
  double first_us = 0;  // the first query (it asks the index)
  std::size_t online = 0, within1 = 0, within2 = 0, searched = 0, tracking_evaluations = 0;
  double rss_start = 0, rss_end = 0;  // MB after the warm-up and at the end
};

StreamRun run_stream(const Map& map, const LocalizerConfig& config, const DriveWorld& w) {
  const std::size_t frames = map.frame_count(), queries = w.queries.rows();
  const auto t_setup = Clock::now();
  Localizer loc(map, config);
  StreamRun run;
  run.setup_us = us_since(t_setup);
  run.all_us.reserve(queries);
  run.tracking_us.reserve(queries);
  auto score_final = [&](const std::vector<PathEntry>& entries) {
    for (const PathEntry& e : entries) {
      if (!e.real) continue;
      const std::size_t d = frame_distance(e.match.frame, w.truth[e.query], frames, true);
      run.within1 += d <= 1;
      run.within2 += d <= 2;
    }
  };
  const std::size_t warm = std::min<std::size_t>(1000, queries / 10);
  run.rss_start = rss_mb();
  for (std::size_t q = 0; q < queries; ++q) {
    const auto t0 = Clock::now();
    const LocalizeResult r = loc.localize(w.queries, q);
    const double us = us_since(t0);
    score_final(loc.take_final_path());  // a consumer takes final answers as they come
    if (q == warm) run.rss_start = rss_mb();
    if (q == 0)
      run.first_us = us;
    else
      run.all_us.push_back(us);
    if (r.candidates_searched)
      ++run.searched;
    else
      run.tracking_us.push_back(us), run.tracking_evaluations += r.evaluations;
    const bool right =
        r.matched && frame_distance(r.match.frame, w.truth[q], frames, true) <= kAccurate;
    run.online += right;
    run.per_query.push_back({us, r.candidates_searched, right, r.evaluations,
                             r.candidate_evaluations});
  }
  run.rss_end = rss_mb();
  score_final(loc.finish());
  return run;
}

double mean(const std::vector<double>& v) {
  double sum = 0;
  for (double x : v) sum += x;
  return v.empty() ? 0 : sum / static_cast<double>(v.size());
}

// --times: one CSV row per query of the shipped run, appended (the header is written when the
// benchmarks are registered), so that a p99 can be traced to the queries that make it.
void append_times(const std::string& path, const std::string& name, const StreamRun& run) {
  std::ofstream out(path, std::ios::app);
  if (!out) throw Error("bench scaling: cannot open " + path + " to append the query times");
  for (std::size_t q = 0; q < run.per_query.size(); ++q) {
    const StreamRun::Query& x = run.per_query[q];
    out << name << ',' << q << ',' << x.us << ',' << (x.asked ? 1 : 0) << ',' << x.evaluations
        << ',' << x.candidate_evaluations << ',' << (x.right ? 1 : 0) << '\n';
  }
  if (!out) throw Error("bench scaling: writing " + path + " failed");
}

void scaling_case(benchmark::State& state, DescriptorKind kind, std::size_t frames,
                  std::size_t dims, bool float16, std::size_t pq, std::size_t queries,
                  const LocalizerConfig& shipped_config, std::string* shipped_index,
                  const std::string& times_path) {
  for (auto _ : state) {
    release_free_memory();
    const bool peak_known = reset_peak_rss();
    const double rss_before = rss_mb();
    auto t0 = Clock::now();

    DriveWorldParams p;
    p.kind = kind;
    p.dims = dims;
    p.frames = frames;
    p.queries = queries;
    p.start = frames / 20;
    p.flip_ands = kFlipAnds;
    p.noise_norm = kFloatNoise;
    p.seed = 1000 + frames + (kind == DescriptorKind::Float ? 1 : 0) + (dims == kDims ? 0 : dims);
    p.float16 = float16;  // the same seed: the float32 case's world, rounded
    // A PQ map's world is the float32 case's (float16 beyond 4 GB), then encoded.
    if (pq > 0 && static_cast<double>(frames) * static_cast<double>(dims) * 4 > 4e9) p.float16 = true;
    DriveWorld w = make_drive_world(p);
    Map map = single_sequence_map(std::move(w.map));
    double pq_s = 0;
    if (pq > 0) {
      const auto tp = Clock::now();
      PqTrainOptions po;
      po.subquantizers = pq;
      map.set_pq(train_pq({&map.sequence(0).descriptors()}, po));
      pq_s = us_since(tp) / 1e6;
    }
    const DescriptorMatrix& refs = map.sequence(0).descriptors();
    const double world_s = us_since(t0) / 1e6;
    auto near_truth = [&](std::size_t frame, std::size_t q) {
      return frame_distance(frame, w.truth[q], frames, true) <= kAccurate;
    };

    // The graph search over the stream, set up for tracking.
    const double rss_built = rss_mb();
    const StreamRun tracking = run_stream(map, tracking_localizer_config(), w);
    const Percentiles graph = percentiles(tracking.tracking_us);

    // The exhaustive search and the exact-scan relocalization on the same spread queries.
    const std::size_t scans = std::clamp<std::size_t>(
        static_cast<std::size_t>(kScanBytes / static_cast<double>(refs.size_bytes())), kMinScans,
        kMaxScans);
    std::vector<std::uint32_t> bits(refs.is_binary() ? frames : 0);
    std::vector<float> dist(refs.is_binary() ? 0 : frames);
    std::vector<double> exhaustive_us, exact_us;
    std::size_t exhaustive_right = 0, exact_found = 0;
    ExactScanIndex exact(FloatMetric::L2);
    exact.add_sequence(refs);
    const std::vector<std::size_t> scan_rows = spread(scans, queries);
    for (std::size_t q : scan_rows) {
      t0 = Clock::now();
      const std::size_t best = exhaustive_nearest(refs, w.queries, q, bits, dist);
      exhaustive_us.push_back(us_since(t0));
      exhaustive_right += near_truth(best, q);
      t0 = Clock::now();
      const std::vector<Candidate> got = exact.search(w.queries, q, kCandidates);
      exact_us.push_back(us_since(t0));
      exact_found += std::any_of(got.begin(), got.end(),
                                 [&](const Candidate& c) { return near_truth(c.frame.frame, q); });
    }

    // The approximate index.
    const std::string spec = approx_spec(kind, frames);
    t0 = Clock::now();
    const auto approx = make_candidate_index(spec, FloatMetric::L2);
    approx->add_sequence(refs);
    approx->build();
    const double approx_build_s = us_since(t0) / 1e6;
    std::vector<double> approx_us;
    std::size_t approx_found = 0;
    double approx_costed = 0;
    const std::vector<std::size_t> approx_rows = spread(kApproxQueries, queries);
    for (std::size_t q : approx_rows) {
      t0 = Clock::now();
      const std::vector<Candidate> got = approx->search(w.queries, q, kCandidates);
      approx_us.push_back(us_since(t0));
      approx_costed += static_cast<double>(approx->last_search_cost());
      approx_found += std::any_of(got.begin(), got.end(),
                                  [&](const Candidate& c) { return near_truth(c.frame.frame, q); });
    }
    // The shipped config (configs/default.yaml: candidates when unsure, m = 1.5) with the
    // approximate index instead of the exact scan, which at 1M frames would take minutes.
    // The shipped config as shipped (candidate_index auto): what it chose for this map.
    LocalizerConfig shipped = shipped_config;
    *shipped_index = Localizer(map, shipped).candidate_index_name();
    const StreamRun shipped_run = run_stream(map, shipped, w);
    const Percentiles shipped_times = percentiles(shipped_run.all_us);
    if (!times_path.empty())
      append_times(times_path, case_name(kind, frames, dims, float16, pq), shipped_run);
    // The same with the exact scan: the accuracy the chosen index must keep.
    LocalizerConfig shipped_exact = shipped;
    shipped_exact.candidate_index = "exact";
    const StreamRun exact_run = run_stream(map, shipped_exact, w);
    const Percentiles exact_times = percentiles(exact_run.all_us);
    // The fixed schedule (relocalization_confidence 0: candidates every 2 queries however
    // sure the search is), with the chosen index and with the exact scan: what the gate
    // saves.
    LocalizerConfig schedule = shipped;
    schedule.search.relocalization_confidence = 0.0f;
    const StreamRun schedule_run = run_stream(map, schedule, w);
    const Percentiles schedule_times = percentiles(schedule_run.all_us);
    LocalizerConfig schedule_exact = schedule;
    schedule_exact.candidate_index = "exact";
    const StreamRun schedule_exact_run = run_stream(map, schedule_exact, w);
    const double peak = peak_rss_mb();

    const Percentiles ex = percentiles(exhaustive_us), ex_scan = percentiles(exact_us),
                      ap = percentiles(approx_us);
    const double nq = static_cast<double>(queries);
    const double nf = static_cast<double>(frames);
    auto& c = state.counters;
    c["frames"] = nf;
    c["dims"] = static_cast<double>(dims);
    c["float16"] = float16 ? 1 : 0;
    c["pq_bytes"] = static_cast<double>(pq);
    c["pq_train_encode_s"] = pq_s;
    c["binary"] = kind == DescriptorKind::Binary ? 1 : 0;
    c["stream_queries"] = nq;
    c["tracking_queries"] = static_cast<double>(tracking.tracking_us.size());
    c["relocalizing_share"] = static_cast<double>(tracking.searched) / nq;
    c["graph_median_us"] = graph.median;
    c["graph_p95_us"] = graph.p95;
    c["graph_p99_us"] = graph.p99;
    c["graph_evals_per_query"] =
        tracking.tracking_us.empty()
            ? 0
            : static_cast<double>(tracking.tracking_evaluations) / tracking.tracking_us.size();
    c["accuracy_online_2"] = static_cast<double>(tracking.online) / nq;
    c["accuracy_1"] = static_cast<double>(tracking.within1) / nq;
    c["accuracy_2"] = static_cast<double>(tracking.within2) / nq;
    c["shipped_mean_us"] = mean(shipped_run.all_us);
    c["shipped_median_us"] = shipped_times.median;
    c["shipped_p99_us"] = shipped_times.p99;
    c["shipped_first_query_ms"] = shipped_run.first_us / 1e3;
    c["shipped_setup_s"] = shipped_run.setup_us / 1e6;
    c["shipped_accuracy_online_2"] = static_cast<double>(shipped_run.online) / nq;
    c["shipped_accuracy_2"] = static_cast<double>(shipped_run.within2) / nq;
    c["shipped_asked_share"] = static_cast<double>(shipped_run.searched) / nq;
    c["shipped_exact_median_us"] = exact_times.median;
    c["shipped_exact_p99_us"] = exact_times.p99;
    c["shipped_exact_accuracy_2"] = static_cast<double>(exact_run.within2) / nq;
    c["shipped_exact_accuracy_online_2"] = static_cast<double>(exact_run.online) / nq;
    c["shipped_accuracy_loss"] = c["shipped_exact_accuracy_2"] - c["shipped_accuracy_2"];
    c["schedule_median_us"] = schedule_times.median;
    c["schedule_p99_us"] = schedule_times.p99;
    c["schedule_accuracy_2"] = static_cast<double>(schedule_run.within2) / nq;
    c["schedule_accuracy_online_2"] = static_cast<double>(schedule_run.online) / nq;
    c["schedule_asked_share"] = static_cast<double>(schedule_run.searched) / nq;
    c["schedule_exact_accuracy_2"] = static_cast<double>(schedule_exact_run.within2) / nq;
    c["schedule_exact_asked_share"] = static_cast<double>(schedule_exact_run.searched) / nq;
    // The gate against the fixed schedule with the same (exact) candidates.
    c["gate_accuracy_loss"] = c["schedule_exact_accuracy_2"] - c["shipped_exact_accuracy_2"];
    c["exhaustive_median_us"] = ex.median;
    c["exhaustive_p95_us"] = ex.p95;
    c["exhaustive_queries"] = static_cast<double>(scan_rows.size());
    c["exhaustive_accuracy_2"] = static_cast<double>(exhaustive_right) / scan_rows.size();
    c["speedup_vs_exhaustive"] = graph.median > 0 ? ex.median / graph.median : 0;
    c["reloc_exact_median_us"] = ex_scan.median;
    c["reloc_exact_p95_us"] = ex_scan.p95;
    c["reloc_exact_found"] = static_cast<double>(exact_found) / scan_rows.size();
    c["reloc_approx_median_us"] = ap.median;
    c["reloc_approx_p95_us"] = ap.p95;
    c["reloc_approx_p99_us"] = ap.p99;
    c["reloc_approx_queries"] = static_cast<double>(approx_rows.size());
    c["reloc_approx_found"] = static_cast<double>(approx_found) / approx_rows.size();
    c["reloc_approx_frames_costed"] = approx_costed / approx_rows.size();
    c["reloc_approx_speedup"] = ap.median > 0 ? ex_scan.median / ap.median : 0;
    c["approx_build_s"] = approx_build_s;
    c["approx_index_mb"] = static_cast<double>(approx->memory_bytes()) / 1e6;
    c["map_bytes_per_frame"] =
        static_cast<double>(map.descriptor_bytes() + map.metadata_bytes()) / nf;
    c["map_mb"] = static_cast<double>(map.descriptor_bytes() + map.metadata_bytes()) / 1e6;
    c["world_s"] = world_s;
    c["rss_build_growth_mb"] = rss_built - rss_before;
    c["rss_stream_growth_mb"] = tracking.rss_end - tracking.rss_start;
    c["rss_peak_growth_mb"] =
        peak_known ? peak - rss_before : std::numeric_limits<double>::quiet_NaN();
    state.SetIterationTime(graph.median * 1e-6);
    state.SetLabel(spec);
  }
}

struct Case {
  DescriptorKind kind;
  std::size_t frames;
  std::size_t dims = kDims;
  bool float16 = false;
  std::size_t pq = 0;
  std::shared_ptr<std::string> shipped_index = std::make_shared<std::string>();
};

double counter(const Measurement& m, const char* key) {
  const auto it = m.counters.find(key);
  return it == m.counters.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

void scaling_summary(const std::vector<Case>& cases, std::size_t queries, const Results& r,
                     std::ostream& os) {
  std::vector<std::pair<Case, const Measurement*>> rows;
  for (const Case& cs : cases)
    if (const Measurement* m = r.find(case_name(cs.kind, cs.frames, cs.dims, cs.float16, cs.pq)))
      rows.push_back({cs, m});
  std::stable_sort(rows.begin(), rows.end(),
                   [](const auto& a, const auto& b) { return a.first.frames < b.first.frames; });
  char line[400];
  auto print = [&](auto&&... args) {
    std::snprintf(line, sizeof line, args...);
    os << line;
  };

  os << "\nScaling: time per query, us (" << queries << "-query stream along the map; "
     << "reloc = one query for the k = " << kCandidates << " nearest frames)\n";
  print("  %-6s %-13s | %8s %8s %8s | %9s %9s | %10s %10s | %10s %9s\n", "frames", "kind", "graph",
        "p95", "p99", "reloc ex", "reloc ap", "shipped", "p99", "exhaustive", "speedup");
  for (const auto& [cs, m] : rows) {
    auto v = [&](const char* k) { return counter(*m, k); };
    print("  %-6s %-13s | %8.2f %8.2f %8.2f | %9.1f %9.1f | %10.1f %10.1f | %10.1f %8.0fx\n",
          size_label(cs.frames).c_str(), kind_label(cs.kind, cs.dims, cs.float16, cs.pq).c_str(), v("graph_median_us"),
          v("graph_p95_us"), v("graph_p99_us"), v("reloc_exact_median_us"),
          v("reloc_approx_median_us"), v("shipped_mean_us"), v("shipped_p99_us"),
          v("exhaustive_median_us"), v("speedup_vs_exhaustive"));
  }
  os << "  graph / p95 / p99: Localizer::localize while tracking (queries that asked the "
        "candidate index nothing; shipped config but relocalization only when lost, m = -1);\n"
        "  reloc ex / ap: the exact scan / the approximate index (lsh for binary, kdtree for "
        "float, as below);\n"
        "  shipped / p99: mean and p99 over all queries but the first (which builds the index) "
        "with the shipped config (the index asked when unsure, m = 1.5) and the index auto chose;"
        "\n  exhaustive: every frame costed, the nearest taken (FI); speedup = exhaustive / graph "
        "median.\n";

  os << "\nScaling: accuracy and memory\n";
  print("  %-6s %-13s | %6s %6s %6s %7s %6s | %6s %6s | %7s %8s %8s %7s %7s | %s\n", "frames",
        "kind", "online", "final1", "final2", "shipped", "FI", "ex fnd", "ap fnd", "B/frame",
        "index MB", "build s", "stream", "peak MB", "approximate index");
  for (const auto& [cs, m] : rows) {
    auto v = [&](const char* k) { return counter(*m, k); };
    print(
        "  %-6s %-13s | %6.3f %6.3f %6.3f %7.3f %6.3f | %6.2f %6.2f | %7.0f %8.1f %8.2f %+7.1f "
        "%7.0f "
        "| %s\n",
        size_label(cs.frames).c_str(), kind_label(cs.kind, cs.dims, cs.float16, cs.pq).c_str(), v("accuracy_online_2"),
        v("accuracy_1"), v("accuracy_2"), v("shipped_accuracy_2"), v("exhaustive_accuracy_2"),
        v("reloc_exact_found"), v("reloc_approx_found"), v("map_bytes_per_frame"),
        v("approx_index_mb"), v("approx_build_s"), v("rss_stream_growth_mb"),
        v("rss_peak_growth_mb"), m->label.c_str());
  }
  os << "  online: share of all queries answered with a match within 2 frames of the truth when "
        "they came; final1 / final2: on the final path (revised answers), within 1 / 2;\n"
        "  shipped: final2 with the shipped config; FI: the exhaustive search's answers within 2;"
        " ex / ap fnd: the true place (+-2) among the k candidates of the exact scan / the index;\n"
        "  B/frame: map bytes per frame (descriptors and metadata); index MB / build s: the "
        "approximate index; stream: resident MB growth over the tracking stream; peak: peak\n"
        "  resident MB above the case's start. Queries: binary = the map frame with each bit "
        "flipped with p = 1/8; float = the map vector + noise of 0.3 of its norm, renormalised.\n";

  os << "\nScaling: the shipped config (candidate_index auto, the index asked only when unsure) "
        "vs the exact scan, and the fixed schedule (relocalization_confidence 0)\n";
  print("  %-6s %-13s | %8s %8s %6s %6s | %8s %8s %6s | %8s %8s %6s %6s %6s | %s\n", "frames",
        "kind", "median", "p99", "asked", "acc2", "ex med", "ex p99", "ex acc", "sched", "p99",
        "asked", "acc2", "ex acc", "chosen index");
  for (const auto& [cs, m] : rows) {
    auto v = [&](const char* k) { return counter(*m, k); };
    print("  %-6s %-13s | %8.1f %8.1f %6.3f %6.3f | %8.1f %8.1f %6.3f | %8.1f %8.1f %6.3f %6.3f "
          "%6.3f | %s\n",
          size_label(cs.frames).c_str(), kind_label(cs.kind, cs.dims, cs.float16, cs.pq).c_str(),
          v("shipped_median_us"), v("shipped_p99_us"), v("shipped_asked_share"),
          v("shipped_accuracy_2"), v("shipped_exact_median_us"), v("shipped_exact_p99_us"),
          v("shipped_exact_accuracy_2"), v("schedule_median_us"), v("schedule_p99_us"),
          v("schedule_asked_share"), v("schedule_accuracy_2"), v("schedule_exact_accuracy_2"),
          cs.shipped_index->c_str());
  }
  os << "  median / p99: us a query over all but the first; asked: share of queries that asked "
        "the candidate index; acc2: final path within 2 frames;\n"
        "  ex: the same config with candidate_index exact; sched: relocalization_confidence 0 "
        "(candidates every 2 queries), with the chosen index (ex acc: with the exact scan).\n";
}

void scaling_json(const std::vector<Case>& cases, std::size_t queries, const std::string& config,
                  const Results& r, nlohmann::ordered_json& out) {
  nlohmann::ordered_json s;
  s["dims"] = kDims;
  s["stream_queries"] = queries;
  s["candidates"] = kCandidates;
  s["accurate_within_frames"] = kAccurate;
  s["binary_queries"] = "map code with each bit flipped with p = 1/8";
  s["float_queries"] = "unit map vector + normal noise of norm 0.3, renormalised";
  s["graph_config"] =
      "shipped defaults, relocalization_interval 0, non_match_cost -1, candidate_index exact";
  s["shipped_config"] = config.empty()
                            ? std::string("shipped defaults, candidate_index auto (shipped_index)")
                            : config + " (shipped_index: the index it chose)";
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const Case& cs : cases) {
    const Measurement* m = r.find(case_name(cs.kind, cs.frames, cs.dims, cs.float16, cs.pq));
    if (m == nullptr) continue;
    nlohmann::ordered_json row;
    row["frames"] = cs.frames;
    row["kind"] = cs.kind == DescriptorKind::Binary ? "binary"
                  : cs.pq > 0                       ? "pq"
                  : cs.float16                      ? "float16"
                                                    : "float";
    row["approx_index"] = m->label;
    row["shipped_index"] = *cs.shipped_index;
    for (const auto& [key, value] : m->counters)
      if (key != "frames" && key != "binary")  // written above
        row[key] = json_number(value);
    rows.push_back(std::move(row));
  }
  s["rows"] = std::move(rows);
  out["scaling"] = std::move(s);
}

BenchSuite make_scaling_suite() {
  auto opts = std::make_shared<ScalingOptions>();
  auto cases = std::make_shared<std::vector<Case>>();
  BenchSuite s;
  s.name = "scaling";
  s.description =
      "Graph search, relocalization and exhaustive search on 1k-1M frame maps, binary and "
      "float: time per query, accuracy, memory";
  s.add_options = [opts](CLI::App& sub) {
    sub.add_option("--sizes", opts->sizes,
                   "Map sizes in frames, comma-separated, k and M allowed (default 1k,10k,100k,1M)")
        ->check(parses_with(parse_sizes, "SIZES"));
    sub.add_option("--kinds", opts->kinds,
                   "Descriptor kinds: binary, float (256-d), float512, float4096, and a float "
                   "kind with -f16 for a float16 map (float512-f16, float4096-f16) or -pqM for "
                   "a map of M-byte PQ codes (float4096-pq128); default binary,float)")
        ->check(parses_with(parse_kinds, "KINDS"));
    sub.add_option("--queries", opts->queries, "Queries in each stream (default 20000)")
        ->check(CLI::Range(static_cast<std::size_t>(100), static_cast<std::size_t>(1'000'000)));
    sub.add_option("--config", opts->config,
                   "The shipped localizer's config (default: configs/default.yaml's values, "
                   "built in), e.g. configs/constant-speed.yaml; the targets stay the default's")
        ->check(CLI::ExistingFile);
    sub.add_option("--times", opts->times,
                   "Also write the shipped run's queries to this CSV (case, query, us, asked, "
                   "evaluations, candidate_evaluations, right): what makes its p99");
  };
  s.register_benchmarks = [opts, cases] {
    cases->clear();
    if (!opts->times.empty()) {
      std::ofstream out(opts->times, std::ios::trunc);
      out << "case,query,us,asked,evaluations,candidate_evaluations,right\n";
      if (!out) throw Error("bench scaling: cannot write " + opts->times);
    }
    const std::vector<std::size_t> sizes = parse_sizes(opts->sizes);
    const auto shipped = std::make_shared<const LocalizerConfig>(
        opts->config.empty() ? LocalizerConfig{} : load_localizer_config(opts->config));
    for (const KindDims kd : parse_kinds(opts->kinds))
      for (std::size_t frames : sizes) {
        const DescriptorKind kind = kd.kind;
        const std::size_t dims = kd.dims;
        const bool half = kd.float16;
        const std::size_t pq = kd.pq;
        // What the world is drawn in (a PQ map: float32, float16 beyond 4 GB).
        const double bytes =
            static_cast<double>(frames) *
            (kind == DescriptorKind::Binary ? dims / 8.0
             : pq > 0 ? (static_cast<double>(frames) * dims * 4 > 4e9 ? dims * 2.0 : dims * 4.0)
                      : dims * (half ? 2.0 : 4.0));
        if (bytes > kMaxMapBytes)
          throw Error(size_label(frames) + " frames of " + kind_label(kind, dims, half, pq) +
                      " is " + std::to_string(static_cast<long long>(bytes / 1e9)) +
                      " GB of descriptors, more than this suite holds (8.2 GB)");
        Case cs{kind, frames, dims, half, pq};
        cases->push_back(cs);
        const std::size_t queries = opts->queries;
        const std::string times = opts->times;
        benchmark::RegisterBenchmark(
            case_name(kind, frames, dims, half, pq).c_str(),
            [kind, frames, dims, half, pq, queries, cs, shipped, times](benchmark::State& st) {
              scaling_case(st, kind, frames, dims, half, pq, queries, *shipped,
                           cs.shipped_index.get(), times);
            })
            ->Iterations(1)
            ->UseManualTime()
            ->Unit(benchmark::kMicrosecond);
      }
  };
  s.summary = [opts, cases](const Results& r, std::ostream& os) {
    if (!opts->config.empty()) os << "Shipped localizer: " << opts->config << "\n";
    scaling_summary(*cases, opts->queries, r, os);
  };
  s.json = [opts, cases](const Results& r, nlohmann::ordered_json& out) {
    scaling_json(*cases, opts->queries, opts->config, r, out);
  };
  using K = Target::Kind;
  const std::string b1k = case_name(DescriptorKind::Binary, 1'000),
                    b1m = case_name(DescriptorKind::Binary, 1'000'000),
                    f1k = case_name(DescriptorKind::Float, 1'000),
                    f1m = case_name(DescriptorKind::Float, 1'000'000),
                    f4k100k = case_name(DescriptorKind::Float, 100'000, 4096),
                    f512_1m = case_name(DescriptorKind::Float, 1'000'000, 512),
                    h4k1m = case_name(DescriptorKind::Float, 1'000'000, 4096, true),
                    h512_1m = case_name(DescriptorKind::Float, 1'000'000, 512, true),
                    pq512_1m = case_name(DescriptorKind::Float, 1'000'000, 512, false, 64),
                    pq4k100k = case_name(DescriptorKind::Float, 100'000, 4096, false, 128);
  s.targets = {
      {"graph tracking vs exhaustive, 1M binary (speed-up)", K::AtLeast, b1m,
       "speedup_vs_exhaustive", 100.0, "x"},
      {"graph tracking vs exhaustive, 1M float (speed-up)", K::AtLeast, f1m,
       "speedup_vs_exhaustive", 100.0, "x"},
      {"graph tracking median, 1M binary", K::AtMost, b1m, "graph_median_us", 20.0, "us"},
      {"graph tracking median, 1M float", K::AtMost, f1m, "graph_median_us", 20.0, "us"},
      {"graph tracking p99, 1M binary", K::AtMost, b1m, "graph_p99_us", 50.0, "us"},
      {"graph tracking median 1M / 1k, binary (flat)", K::RatioAtMost, b1m, b1k, 3.0, "",
       "graph_median_us"},
      {"graph tracking median 1M / 1k, float (flat)", K::RatioAtMost, f1m, f1k, 3.0, "",
       "graph_median_us"},
      {"graph accuracy (within 2 frames), 1M binary", K::AtLeast, b1m, "accuracy_2", 0.95, ""},
      {"graph accuracy (within 2 frames), 1M float", K::AtLeast, f1m, "accuracy_2", 0.95, ""},
      {"resident MB growth over the stream, 1M float", K::AtMost, f1m, "rss_stream_growth_mb", 16.0,
       "MB"},
      {"relocalization, LSH vs exact scan, 1M binary (speed-up)", K::AtLeast, b1m,
       "reloc_approx_speedup", 10.0, "x"},
      {"relocalization, kd-tree vs exact scan, 1M float (speed-up)", K::AtLeast, f1m,
       "reloc_approx_speedup", 10.0, "x"},
      // Issue 15: the shipped config on NetVLAD-sized floats.
      {"shipped median, 100k float4096", K::AtMost, f4k100k, "shipped_median_us", 100.0, "us"},
      {"shipped p99, 100k float4096", K::AtMost, f4k100k, "shipped_p99_us", 1000.0, "us"},
      {"shipped accuracy loss vs exact scan, 100k float4096", K::AtMost, f4k100k,
       "shipped_accuracy_loss", 0.005, ""},
      {"shipped median, 1M float512", K::AtMost, f512_1m, "shipped_median_us", 100.0, "us"},
      {"shipped p99, 1M float512", K::AtMost, f512_1m, "shipped_p99_us", 1000.0, "us"},
      {"shipped accuracy loss vs exact scan, 1M float512", K::AtMost, f512_1m,
       "shipped_accuracy_loss", 0.005, ""},
      {"the gate's accuracy loss vs the fixed schedule (exact scans), 100k float4096", K::AtMost,
       f4k100k, "gate_accuracy_loss", 0.005, ""},
      // Issue 15: float16 maps (the map load and resident memory of 10^6 x 4096 float16 are
      // measured by `bench float16-map`).
      {"shipped median, 1M float4096-f16", K::AtMost, h4k1m, "shipped_median_us", 100.0, "us"},
      {"shipped p99, 1M float4096-f16", K::AtMost, h4k1m, "shipped_p99_us", 1000.0, "us"},
      {"shipped accuracy loss vs exact scan, 1M float4096-f16", K::AtMost, h4k1m,
       "shipped_accuracy_loss", 0.005, ""},
      {"shipped median, 1M float512-f16", K::AtMost, h512_1m, "shipped_median_us", 100.0, "us"},
      {"shipped p99, 1M float512-f16", K::AtMost, h512_1m, "shipped_p99_us", 1000.0, "us"},
      {"shipped accuracy loss vs exact scan, 1M float512-f16", K::AtMost, h512_1m,
       "shipped_accuracy_loss", 0.005, ""},
      // PQ maps (build-map --pq): the same bar, and the map's size against float32's.
      {"shipped median, 1M float512-pq64", K::AtMost, pq512_1m, "shipped_median_us", 100.0, "us"},
      {"shipped p99, 1M float512-pq64", K::AtMost, pq512_1m, "shipped_p99_us", 1000.0, "us"},
      {"shipped accuracy loss vs exact scan, 1M float512-pq64", K::AtMost, pq512_1m,
       "shipped_accuracy_loss", 0.005, ""},
      {"map bytes a frame, 1M float512-pq64 / float512", K::RatioAtMost, pq512_1m, f512_1m, 0.1,
       "", "map_bytes_per_frame"},
      {"shipped median, 100k float4096-pq128", K::AtMost, pq4k100k, "shipped_median_us", 100.0, "us"},
      {"shipped accuracy loss vs exact scan, 100k float4096-pq128", K::AtMost, pq4k100k,
       "shipped_accuracy_loss", 0.005, ""},
  };
  return s;
}

const RegisterBenchSuite scaling_suite(make_scaling_suite);

}  // namespace
}  // namespace seqloc::app
