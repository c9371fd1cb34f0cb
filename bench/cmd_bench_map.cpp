// `seqloc bench map`: builds, saves and loads synthetic maps of 10k, 100k and 1M frames
// (random 256-bit codes; several drives of one long route with positions, timestamps and
// image paths) and prints build, save and load times, memory per frame and the spatial
// index comparison, against the targets of the maps issue:
//   - loading 1M frames (memory-mapped, checksums verified) in under one second;
//   - memory per frame beyond its descriptor under 64 bytes.
// Each step runs once: at these sizes a step takes long enough to time on its own, and a
// full run must stay under a minute (about 10 s here). Loads run on a warm page cache (the
// map was just written; a cold disk adds its read time for the checksum pass), in this
// process and - for the targets - in a fresh child process (`bench map --measure-load`),
// whose resident growth is not hidden by memory the allocator kept from earlier steps.
//
// Hung under `bench` (bench/cmd_bench.cpp registers it with order 90; this registers later).
#include <malloc.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "apps/command_registry.hpp"
#include "bench/bench_harness.hpp"
#include "io/error.hpp"
#include "maps/correspondences.hpp"
#include "maps/map_io.hpp"
#include "maps/topology.hpp"

namespace fs = std::filesystem;

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;

// Freed memory back to the system, so that a later RSS difference is the new data only.
double settled_rss() {
  malloc_trim(0);
  return resident_bytes();
}

DescriptorSpec bench_spec() {
  DescriptorSpec s;
  s.kind = DescriptorKind::Binary;
  s.dims = 256;
  s.method = "ldb";
  s.channels = {"grey"};
  s.ldb_selection = "even256";
  return s;
}

// `sequences` drives of one smooth route, each ~1.5 m between frames with jitter, 0-2 m
// to the side, starting somewhere within the first 30 m: the shape of repeated drives of
// an area, so each frame has about one partner per other drive.
Map synthetic_map(std::size_t frames, std::size_t sequences, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t per = frames / sequences;
  // The route: heading does a slow random walk; points every metre.
  const std::size_t route_points = static_cast<std::size_t>(per * 1.7) + 100;
  std::vector<double> rx(route_points), ry(route_points), rh(route_points);
  double heading = 0, x = 0, y = 0;
  for (std::size_t i = 0; i < route_points; ++i) {
    heading += (u(rng) - 0.5) * 0.05;
    x += std::cos(heading);
    y += std::sin(heading);
    rx[i] = x;
    ry[i] = y;
    rh[i] = heading;
  }
  Map map(bench_spec());
  for (std::size_t t = 0; t < sequences; ++t) {
    const std::size_t n = t + 1 == sequences ? frames - per * (sequences - 1) : per;
    SequenceParts p;
    p.name = "drive" + std::to_string(t);
    p.condition = t % 2 ? "night" : "day";
    p.descriptors = DescriptorMatrix::binary(n, 256);
    std::uint64_t* codes = p.descriptors.mutable_code(0);
    for (std::size_t i = 0; i < n * 4; ++i) codes[i] = rng();
    p.timestamps.resize(n);
    p.positions.resize(n);
    std::vector<std::string> paths(n);
    double s = 30.0 * u(rng);
    const double side = 2.0 * u(rng);
    for (std::size_t i = 0; i < n; ++i) {
      const auto k = std::min(route_points - 1, static_cast<std::size_t>(s));
      p.positions[i] = {rx[k] - side * std::sin(rh[k]), ry[k] + side * std::cos(rh[k])};
      p.timestamps[i] = 1.7e9 + 0.1 * static_cast<double>(i);
      char name[96];
      std::snprintf(name, sizeof name, "/data/drives/drive%zu/frame_%07zu.png", t, i);
      paths[i] = name;
      s += 1.5 * (0.8 + 0.4 * u(rng));
    }
    p.source_kind = SourceKind::Images;
    p.sources = PathPool::build(paths);
    map.add_sequence(Sequence(std::move(p)));
  }
  return map;
}

struct SizeResult {
  std::size_t frames = 0;
  std::size_t sequences = 0;
  double build_s = 0;        // sequences into the map + correspondences (grid)
  double corr_grid_s = 0;    // the correspondences alone
  double corr_kdtree_s = 0;  // the same with FLANN's kd-tree (identical pairs)
  bool indexes_agree = false;
  std::size_t pairs = 0;
  double save_s = 0;
  double disk_bytes = 0;
  double load_s = 0;               // memory-mapped, checksums verified
  double load_noverify_s = 0;      // memory-mapped, sizes only
  double load_copy_s = 0;          // descriptors copied into memory, verified
  double map_bytes_per_frame = 0;  // Map::metadata_bytes() / frames (heap accounting)
  double rss_bytes_per_frame = 0;  // resident growth of a memory-mapped load / frames
  double topology_s = 0;
  double topology_bytes_per_frame = 0;
  std::size_t places = 0;
  double lookup_ns = 0;  // one M(j, t) with decoding of its entries
  // The same verified, memory-mapped load in a fresh process (what a command pays: no
  // warm allocator, no reused pages), and that process's resident growth per frame.
  double fresh_load_s = -1;
  double fresh_rss_bytes_per_frame = -1;
};

// Loads `path` (memory-mapped, verified) and prints "load_s rss_growth_bytes frames": run
// in a child process by the benchmark.
void measure_load(const std::string& path) {
  const double before = settled_rss();
  const auto t0 = Clock::now();
  const Map map = load_map(path);
  const double secs = seconds_since(t0);
  const double after = settled_rss();
  std::printf("%.6f %.0f %zu\n", secs, after - before, map.frame_count());
}

// Runs measure_load in a fresh `seqloc` process; false when that is not possible.
bool fresh_load(const std::string& path, double& secs, double& rss_per_frame) {
  // Before: "<exe> bench map ...", which seqloc-bench refused ("bench bench"), so the fresh
  // process rows were silently missing.
  const std::string cmd = self_command("map --measure-load '" + path + "'");
  if (cmd.empty()) return false;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return false;
  double growth = 0;
  std::size_t frames = 0;
  const int got = std::fscanf(p, "%lf %lf %zu", &secs, &growth, &frames);
  const int status = pclose(p);
  if (got != 3 || status != 0 || frames == 0) return false;
  rss_per_frame = growth / static_cast<double>(frames);
  return true;
}

SizeResult run_size(std::size_t frames, std::size_t sequences, const fs::path& dir,
                    bool compare_indexes, bool keep) {
  SizeResult r;
  r.frames = frames;
  r.sequences = sequences;
  const std::string path = (dir / ("map" + std::to_string(frames))).string();
  {
    Map map = synthetic_map(frames, sequences, 42 + frames);
    std::vector<std::size_t> all(map.sequence_count());
    for (std::size_t t = 0; t < all.size(); ++t) all[t] = t;
    auto t0 = Clock::now();
    const auto grid =
        correspondences_for(map, all, CorrespondenceRule::Positions, 25.0, SpatialIndex::Grid);
    r.corr_grid_s = seconds_since(t0);
    if (compare_indexes) {
      t0 = Clock::now();
      const auto kd =
          correspondences_for(map, all, CorrespondenceRule::Positions, 25.0, SpatialIndex::KdTree);
      r.corr_kdtree_s = seconds_since(t0);
      r.indexes_agree = kd == grid;
    }
    t0 = Clock::now();
    map.add_correspondences(grid);
    r.build_s = r.corr_grid_s + seconds_since(t0);
    r.pairs = map.correspondence_count();
    t0 = Clock::now();
    save_map(map, path, {true});
    r.save_s = seconds_since(t0);
  }
  for (const auto& e : fs::directory_iterator(path))
    r.disk_bytes += static_cast<double>(e.file_size());

  {
    LoadMapOptions o;
    o.verify_checksums = false;
    auto t0 = Clock::now();
    const Map m = load_map(path, o);
    r.load_noverify_s = seconds_since(t0);
  }
  {
    LoadMapOptions o;
    o.memory_map = false;
    auto t0 = Clock::now();
    const Map m = load_map(path, o);
    r.load_copy_s = seconds_since(t0);
  }
  const double before = settled_rss();
  auto t0 = Clock::now();
  const Map map = load_map(path);
  r.load_s = seconds_since(t0);
  const double after = settled_rss();
  const double n = static_cast<double>(frames);
  r.rss_bytes_per_frame = (after - before) / n;
  r.map_bytes_per_frame = static_cast<double>(map.metadata_bytes()) / n;

  t0 = Clock::now();
  const MapTopology topo(map);
  r.topology_s = seconds_since(t0);
  r.topology_bytes_per_frame = static_cast<double>(topo.memory_bytes()) / n;
  r.places = topo.place_count();

  std::mt19937_64 rng(7);
  constexpr std::size_t kLookups = 1'000'000;
  std::vector<FrameId> ids(kLookups);
  for (auto& id : ids) id = static_cast<FrameId>(rng() % map.frame_count());
  std::uint64_t sink = 0;
  t0 = Clock::now();
  for (FrameId id : ids)
    for (FrameId c : map.corresponding(id)) {
      const FrameRef ref = map.ref(c);
      sink += ref.sequence + ref.frame;
    }
  r.lookup_ns = seconds_since(t0) * 1e9 / kLookups;
  if (sink == 42) std::printf(" ");  // keeps the loop
  if (!fresh_load(path, r.fresh_load_s, r.fresh_rss_bytes_per_frame)) {
    r.fresh_load_s = -1;
    r.fresh_rss_bytes_per_frame = -1;
  }
  std::error_code ec;
  if (!keep) fs::remove_all(path, ec);
  return r;
}

struct BenchMapArgs {
  std::vector<std::size_t> sizes{10'000, 100'000, 1'000'000};
  std::size_t sequences = 4;
  std::string json;
  std::string keep;          // write the maps here and leave them
  std::string measure_load;  // internal: the child process of fresh_load()
  bool skip_kdtree = false;
};

void run_bench_map(const BenchMapArgs& a) {
  if (!a.measure_load.empty()) {
    measure_load(a.measure_load);
    return;
  }
  if (a.sequences < 2) throw Error("--sequences must be at least 2");
  const MachineInfo machine = describe_machine();
  std::printf("%s\n", machine_line(machine).c_str());
  std::string tmpl = (fs::temp_directory_path() / "seqloc-bench-map-XXXXXX").string();
  if (a.keep.empty() && ::mkdtemp(tmpl.data()) == nullptr)
    throw Error("cannot create a scratch folder in /tmp");
  const fs::path dir(a.keep.empty() ? tmpl : a.keep);
  std::error_code ec;
  if (!a.keep.empty()) fs::create_directories(dir, ec);
  auto cleanup = [&] {
    if (a.keep.empty()) fs::remove_all(dir, ec);
  };
  std::vector<SizeResult> results;
  try {
    for (std::size_t n : a.sizes) {
      if (n < a.sequences)
        throw Error("--sizes: " + std::to_string(n) + " frames is fewer than the sequences");
      std::printf("map of %zu frames (%zu drives)...\n", n, a.sequences);
      std::fflush(stdout);
      results.push_back(run_size(n, a.sequences, dir, !a.skip_kdtree, !a.keep.empty()));
    }
  } catch (...) {
    cleanup();
    throw;
  }
  cleanup();

  std::printf(
      "\nSynthetic maps: random 256-bit codes, %zu drives of one route, positions, "
      "timestamps, image paths; R = 25 m\n",
      a.sequences);
  std::printf("  %-9s %8s %8s %8s %8s %8s %8s %9s %10s %10s\n", "frames", "build s", "save s",
              "load s", "no-ver s", "copy s", "disk MB", "pairs", "map B/fr", "RSS B/fr");
  for (const auto& r : results)
    std::printf("  %-9zu %8.3f %8.3f %8.3f %8.3f %8.3f %8.1f %9zu %10.1f %10.1f\n", r.frames,
                r.build_s, r.save_s, r.load_s, r.load_noverify_s, r.load_copy_s, r.disk_bytes / 1e6,
                r.pairs, r.map_bytes_per_frame, r.rss_bytes_per_frame);
  std::printf(
      "  (in this process, warm page cache: load = memory-mapped with checksums; no-ver = "
      "sizes only;\n   copy = descriptors read into memory; RSS = resident growth, which "
      "reused allocator memory makes an underestimate here)\n");
  std::printf("\nThe verified memory-mapped load in a fresh process (what a command pays)\n");
  std::printf("  %-9s %10s %14s\n", "frames", "load s", "RSS B/frame");
  for (const auto& r : results)
    if (r.fresh_load_s >= 0)
      std::printf("  %-9zu %10.3f %14.1f\n", r.frames, r.fresh_load_s, r.fresh_rss_bytes_per_frame);
    else
      std::printf("  %-9zu %10s %14s\n", r.frames, "-", "-");
  std::printf("\nCorrespondences from positions (all pairs of drives), seconds\n");
  std::printf("  %-9s %10s %12s %8s   %10s %12s %14s\n", "frames", "grid", "FLANN kd", "same",
              "topology s", "topo B/fr", "M(j,t) ns");
  for (const auto& r : results)
    std::printf("  %-9zu %10.3f %12s %8s   %10.3f %12.1f %14.1f\n", r.frames, r.corr_grid_s,
                a.skip_kdtree ? "-" : std::to_string(r.corr_kdtree_s).substr(0, 6).c_str(),
                a.skip_kdtree ? "-" : (r.indexes_agree ? "yes" : "NO"), r.topology_s,
                r.topology_bytes_per_frame, r.lookup_ns);

  const SizeResult* big = nullptr;
  for (const auto& r : results)
    if (r.frames >= 1'000'000 && (!big || r.frames < big->frames)) big = &r;
  if (!big && !results.empty()) big = &results.back();
  std::printf("\nTargets (informational; measured at %zu frames)\n", big ? big->frames : 0);
  std::printf("  %-58s %12s %10s  %s\n", "target", "measured", "wanted", "result");
  if (big) {
    auto row = [](const char* what, double v, const char* unit, double wanted) {
      char m[32], w[32];
      std::snprintf(m, sizeof m, "%.3g %s", v, unit);
      std::snprintf(w, sizeof w, "< %g", wanted);
      std::printf("  %-58s %12s %10s  %s\n", what, m, w, v < wanted ? "PASS" : "MISS");
    };
    if (big->fresh_load_s >= 0)
      row("load, memory-mapped, checksums verified (fresh process)", big->fresh_load_s, "s", 1.0);
    row("load, memory-mapped, checksums verified (warm process)", big->load_s, "s", 1.0);
    row("load, memory-mapped, sizes only (--no-verify, warm)", big->load_noverify_s, "s", 1.0);
    row("memory per frame beyond descriptors (heap accounting)", big->map_bytes_per_frame, "B",
        64.0);
    if (big->fresh_rss_bytes_per_frame >= 0)
      row("memory per frame beyond descriptors (RSS, fresh process)",
          big->fresh_rss_bytes_per_frame, "B", 64.0);
  }
  if (!a.json.empty()) {
    nlohmann::ordered_json j;
    j["suite"] = "map";
    j["machine"] = machine_json(machine);
    j["sequences"] = a.sequences;
    nlohmann::ordered_json sizes = nlohmann::ordered_json::array();
    for (const auto& r : results) {
      nlohmann::ordered_json s;
      s["frames"] = r.frames;
      s["build_s"] = json_number(r.build_s);
      s["correspondences_grid_s"] = json_number(r.corr_grid_s);
      s["correspondences_kdtree_s"] = json_number(r.corr_kdtree_s);
      s["indexes_agree"] = r.indexes_agree;
      s["pairs"] = r.pairs;
      s["save_s"] = json_number(r.save_s);
      s["disk_bytes"] = r.disk_bytes;
      s["load_s"] = json_number(r.load_s);
      s["load_noverify_s"] = json_number(r.load_noverify_s);
      s["load_copy_s"] = json_number(r.load_copy_s);
      s["fresh_load_s"] = json_number(r.fresh_load_s);
      s["fresh_rss_bytes_per_frame"] = json_number(r.fresh_rss_bytes_per_frame);
      s["map_bytes_per_frame"] = json_number(r.map_bytes_per_frame);
      s["rss_bytes_per_frame"] = json_number(r.rss_bytes_per_frame);
      s["topology_s"] = json_number(r.topology_s);
      s["topology_bytes_per_frame"] = json_number(r.topology_bytes_per_frame);
      s["places"] = r.places;
      s["lookup_ns"] = json_number(r.lookup_ns);
      sizes.push_back(std::move(s));
    }
    j["sizes"] = std::move(sizes);
    write_json_file(a.json, j);
    std::printf("\nResults written to %s\n", a.json.c_str());
  }
}

const RegisterCommand bench_map_command("bench-map", 91, [](CLI::App& app) {
  CLI::App* bench = app.get_subcommand("bench");  // bench/cmd_bench.cpp, order 90
  auto a = std::make_shared<BenchMapArgs>();
  auto* cmd = bench->add_subcommand(
      "map", "Maps: build, save and load 10k / 100k / 1M frames; memory per frame; spatial index");
  cmd->add_option("--sizes", a->sizes, "Frame counts (default 10000 100000 1000000)")
      ->delimiter(',');
  cmd->add_option("--sequences", a->sequences, "Drives per map (default 4)");
  cmd->add_flag("--skip-kdtree", a->skip_kdtree, "Do not time FLANN's kd-tree for comparison");
  cmd->add_option("--json", a->json, "Also write the results as JSON to this file");
  cmd->add_option("--keep", a->keep, "Write the maps into this folder and keep them (mapN)");
  cmd->add_option("--measure-load", a->measure_load)->group("");  // the child of a run
  cmd->callback([a] { run_bench_map(*a); });
});

}  // namespace
}  // namespace seqloc::app
