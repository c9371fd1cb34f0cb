// `seqloc bench float16-map`: a float16 map of NetVLAD-sized vectors (default 10^6 x 4096,
// 8.2 GB of descriptors) written to disk and loaded in a fresh process, against issue 15's
// targets: load < 5 s, resident memory < 10 GB.
//
// The descriptors are streamed to the map's .npy in float16 row by row (a float32 copy of
// 16 GB never exists): random directions, unit length (uniform components from a seeded
// splitmix64: only the file's size and layout matter to the load). The map is then saved
// around that file (hard-linked in, as `map add` keeps loaded sequences) and loaded by a
// child process (`bench float16-map --measure-load DIR`): once with checksums verified, as
// `seqloc localize` loads, and once without (sizes only, `--no-verify`). The child reports
// its load time and resident growth (the memory-mapped descriptors it touched: every page
// is read once by the finite-value check). Loads run on a warm page cache (the map was just
// written; a cold disk adds its read time). Runs once: at this size a step takes seconds.
//
// Hung under `bench` (bench/cmd_bench.cpp registers it with order 90; this registers later).
#include <malloc.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/command_registry.hpp"
#include "bench/bench_harness.hpp"
#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"
#include "io/splitmix.hpp"
#include "maps/map_io.hpp"

namespace fs = std::filesystem;

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;
std::uint64_t splitmix(std::uint64_t& s) { return splitmix64(s); }

struct Float16MapArgs {
  std::string frames = "1M";
  std::size_t dims = 4096;
  std::string dir;           // where the map goes (default: a scratch folder in /tmp)
  bool keep = false;
  std::string json;
  std::string measure_load;  // internal: the child process
  bool no_verify = false;    // internal: the child loads without checksums
};

std::size_t parse_frames(const std::string& t) {
  std::size_t n = 0, i = 0;
  while (i < t.size() && t[i] >= '0' && t[i] <= '9') n = n * 10 + static_cast<std::size_t>(t[i++] - '0');
  const std::string suffix = t.substr(i);
  if (i == 0 || i > 9 || !(suffix.empty() || suffix == "k" || suffix == "M"))
    throw Error("--frames: '" + t + "' is not a frame count (e.g. 100k, 1M)");
  return n * (suffix == "k" ? 1'000 : suffix == "M" ? 1'000'000 : 1);
}

// The child: load, print "seconds resident_growth_bytes frames float16".
void measure_load(const std::string& path, bool verify) {
  malloc_trim(0);
  const double before = resident_bytes();
  const auto t0 = Clock::now();
  LoadMapOptions lo;
  lo.verify_checksums = verify;
  const Map map = load_map(path, lo);
  const double secs = seconds_since(t0);
  malloc_trim(0);
  const double after = resident_bytes();
  std::printf("%.6f %.0f %zu %d\n", secs, after - before, map.frame_count(),
              map.float16() ? 1 : 0);
}

struct LoadResult {
  double seconds = -1, rss_bytes = -1;
  bool ok = false;
};

LoadResult fresh_load(const std::string& path, bool verify) {
  LoadResult r;
  const std::string cmd = self_command("float16-map --measure-load '" + path + "'" +
                                       (verify ? "" : " --no-verify"));
  if (cmd.empty()) return r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::size_t frames = 0;
  int half = 0;
  const int got = std::fscanf(p, "%lf %lf %zu %d", &r.seconds, &r.rss_bytes, &frames, &half);
  const int status = pclose(p);
  r.ok = got == 4 && status == 0 && frames > 0 && half == 1;
  return r;
}

void run_float16_map(const Float16MapArgs& a) {
  if (!a.measure_load.empty()) {
    measure_load(a.measure_load, !a.no_verify);
    return;
  }
  const std::size_t frames = parse_frames(a.frames);
  if (frames == 0 || a.dims == 0) throw Error("--frames and --dims must be at least 1");
  const MachineInfo machine = describe_machine();
  std::printf("%s\n", machine_line(machine).c_str());
  std::string tmpl = (fs::temp_directory_path() / "seqloc-bench-f16-XXXXXX").string();
  if (a.dir.empty() && ::mkdtemp(tmpl.data()) == nullptr)
    throw Error("cannot create a scratch folder in /tmp");
  const fs::path dir(a.dir.empty() ? tmpl : a.dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path npy = dir / "stream.descriptors.npy";
  const std::string map_dir = (dir / "map").string();
  auto cleanup = [&] {
    if (a.keep) return;
    fs::remove(npy, ec);
    fs::remove_all(map_dir, ec);
    if (a.dir.empty()) fs::remove_all(dir, ec);
  };
  const double gb = static_cast<double>(frames) * static_cast<double>(a.dims) * 2 / 1e9;
  std::printf("float16 map: %zu frames x %zu dims = %.2f GB of descriptors, in %s\n", frames,
              a.dims, gb, dir.c_str());
  double write_s = 0, save_s = 0;
  LoadResult verified, sizes_only;
  try {
    // 1. The descriptors, streamed to a '<f2' .npy in chunks of rows.
    auto t0 = Clock::now();
    {
      AtomicFileWriter w(npy.string());
      w.write(npy_header_bytes("<f2", frames, a.dims));
      const std::size_t chunk = std::max<std::size_t>(1, (std::size_t{8} << 20) / (2 * a.dims));
      std::vector<float> row(a.dims);
      std::vector<std::uint16_t> buf(chunk * a.dims);
      std::uint64_t state = 42;
      for (std::size_t first = 0; first < frames; first += chunk) {
        const std::size_t n = std::min(chunk, frames - first);
        for (std::size_t r = 0; r < n; ++r) {
          double ss = 0;
          for (std::size_t d = 0; d < a.dims; ++d) {
            row[d] = static_cast<float>(static_cast<double>(splitmix(state) >> 11) * 0x1.0p-53 - 0.5);
            ss += static_cast<double>(row[d]) * row[d];
          }
          const auto inv = static_cast<float>(1.0 / std::sqrt(ss));
          for (float& v : row) v *= inv;
          float32_to_float16(row.data(), buf.data() + r * a.dims, a.dims);
        }
        w.write(buf.data(), n * a.dims * sizeof(std::uint16_t));
        if ((first / chunk) % 64 == 0) {
          std::printf("\r  writing descriptors: %5.1f%%", 100.0 * static_cast<double>(first) /
                                                            static_cast<double>(frames));
          std::fflush(stdout);
        }
      }
      w.commit();
    }
    write_s = seconds_since(t0);
    std::printf("\r  descriptors written in %.1f s          \n", write_s);
    // 2. A map around the file: saved with it hard-linked in (no second copy).
    t0 = Clock::now();
    {
      NpyReadOptions ro;
      ro.memory_map = true;
      ro.keep_float16 = true;
      DescriptorSpec spec;
      spec.kind = DescriptorKind::Float;
      spec.dims = a.dims;
      spec.method = "external";
      Map map(spec);
      map.set_float16(true);
      SequenceParts parts;
      parts.name = "stream";
      parts.descriptors = read_npy_descriptors(npy.string(), ro);
      Sequence seq(std::move(parts));
      seq.set_storage({{npy.string(), static_cast<std::uint64_t>(fs::file_size(npy)),
                        file_crc32(npy.string())},
                       {}});
      map.add_sequence(std::move(seq));
      map.metadata()["name"] = "float16-bench";
      save_map(map, map_dir, {true});
    }
    fs::remove(npy, ec);  // the map holds its own link
    save_s = seconds_since(t0);
    std::printf("  map saved in %.1f s (checksum, frames, manifest)\n", save_s);
    // 3. Fresh-process loads.
    verified = fresh_load(map_dir, true);
    sizes_only = fresh_load(map_dir, false);
  } catch (...) {
    cleanup();
    throw;
  }
  cleanup();
  if (!verified.ok || !sizes_only.ok)
    throw Error("bench float16-map: the child load did not report (see its messages above)");

  std::printf("\nfloat16 map load (fresh process, warm page cache)\n");
  std::printf("  %-34s %10s %14s\n", "", "load s", "resident GB");
  std::printf("  %-34s %10.2f %14.2f\n", "checksums verified (as localize)", verified.seconds,
              verified.rss_bytes / 1e9);
  std::printf("  %-34s %10.2f %14.2f\n", "sizes only (--no-verify)", sizes_only.seconds,
              sizes_only.rss_bytes / 1e9);
  std::printf("\nTargets (issue 15, 10^6 x 4096 float16):\n");
  const bool full = frames == 1'000'000 && a.dims == 4096;
  auto target = [&](const char* what, double v, double limit, const char* unit) {
    std::printf("  %-44s %8.2f %s <= %.0f %s  %s\n", what, v, unit, limit, unit,
                !full ? "(not the target size)" : v <= limit ? "PASS" : "MISS");
  };
  target("load, checksums verified", verified.seconds, 5, "s");
  target("resident memory after the load", verified.rss_bytes / 1e9, 10, "GB");
  if (!a.json.empty()) {
    nlohmann::ordered_json j;
    j["machine"] = machine_line(machine);
    j["frames"] = frames;
    j["dims"] = a.dims;
    j["descriptor_gb"] = json_number(gb);
    j["write_s"] = json_number(write_s);
    j["save_s"] = json_number(save_s);
    j["load_verified_s"] = json_number(verified.seconds);
    j["load_verified_rss_bytes"] = json_number(verified.rss_bytes);
    j["load_sizes_only_s"] = json_number(sizes_only.seconds);
    j["load_sizes_only_rss_bytes"] = json_number(sizes_only.rss_bytes);
    write_json_file(a.json, j);
    std::printf("\nResults written to %s\n", a.json.c_str());
  }
}

const RegisterCommand bench_float16_map_command("bench-float16-map", 92, [](CLI::App& app) {
  CLI::App* bench = app.get_subcommand("bench");  // bench/cmd_bench.cpp, order 90
  auto a = std::make_shared<Float16MapArgs>();
  auto* cmd = bench->add_subcommand(
      "float16-map",
      "A float16 map (default 10^6 x 4096): streamed to disk, loaded in a fresh process; load "
      "time and resident memory");
  cmd->add_option("--frames", a->frames, "Frames (default 1M; k and M allowed)");
  cmd->add_option("--dims", a->dims, "Floats per descriptor (default 4096)");
  cmd->add_option("--dir", a->dir, "Folder for the map (default: a scratch folder in /tmp)");
  cmd->add_flag("--keep", a->keep, "Keep the map (DIR/map) after the run");
  cmd->add_option("--json", a->json, "Also write the results as JSON to this file");
  cmd->add_option("--measure-load", a->measure_load)->group("");  // the child of a run
  cmd->add_flag("--no-verify", a->no_verify)->group("");
  cmd->callback([a] { run_float16_map(*a); });
});

}  // namespace
}  // namespace seqloc::app
