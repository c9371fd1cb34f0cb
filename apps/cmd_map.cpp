// `seqloc build-map`: recorded drives -> a map directory (maps/build.hpp, maps/map_io.hpp).
// `seqloc map add`:  appends drives to a map, atomically.
// `seqloc map info`: what a map holds.
//
// Other command files hang further `map` subcommands (e.g. `map link`) under this one by
// registering with an order above 21 and calling app.get_subcommand("map")->add_subcommand().
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "apps/command_registry.hpp"
#include "apps/map_lock_cli.hpp"
#include "apps/map_publish.hpp"
#include "apps/progress.hpp"
#include "features/descriptor_config.hpp"
#include "features/pq.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"
#include "maps/build.hpp"
#include "maps/map_config.hpp"
#include "maps/map_io.hpp"
#include "maps/topology.hpp"

namespace fs = std::filesystem;

namespace seqloc::app {
namespace {

// Per-drive options, each applying to the --drive before it on the command line.
struct DriveOptions {
  CLI::Option* drive = nullptr;
  CLI::Option* poses = nullptr;
  CLI::Option* descriptors = nullptr;
  CLI::Option* condition = nullptr;
  CLI::Option* every = nullptr;
  CLI::Option* poses_topic = nullptr;
  CLI::Option* min_distance = nullptr;
  std::vector<std::string> drive_values, poses_values, descriptors_values, condition_values,
      poses_topic_values;
  std::vector<std::size_t> every_values;
  std::vector<double> min_distance_values;
};

void add_drive_options(CLI::App* cmd, DriveOptions& o) {
  o.drive = cmd->add_option("--drive", o.drive_values,
                            "NAME=PATH: an image folder, image list, video, ROS bag topic "
                            "(drive.bag:/camera/image_raw) or descriptors .npy "
                            "(repeatable; the options below apply to the --drive before them)");
  o.drive->required();
  o.poses = cmd->add_option("--poses", o.poses_values,
                            "Pose CSV of the drive (frame or timestamp column; x,y metres or "
                            "lat,lon degrees)");
  o.descriptors = cmd->add_option("--descriptors", o.descriptors_values,
                                  "Precomputed descriptors of the drive (.npy, one row per frame)");
  o.condition = cmd->add_option("--condition", o.condition_values,
                                "Condition label of the drive (e.g. winter, night)");
  o.every = cmd->add_option("--every", o.every_values,
                            "Video and bag drives: keep every k-th frame (default 1)");
  o.poses_topic =
      cmd->add_option("--poses-topic", o.poses_topic_values,
                      "Bag drives: the bag's topic of positions (sensor_msgs/NavSatFix, "
                      "nav_msgs/Odometry or geometry_msgs/PoseStamped), matched to the "
                      "images by time stamp");
  o.min_distance = cmd->add_option("--min-distance", o.min_distance_values,
                                   "Bag drives with positions: keep a frame only when it is this "
                                   "many metres from the last kept one");
}

std::vector<DriveInput> collect_drives(const CLI::App* cmd, const DriveOptions& o) {
  std::vector<DriveInput> drives;
  std::map<const CLI::Option*, std::size_t> used;
  for (const CLI::Option* opt : cmd->parse_order()) {
    const std::size_t k = used[opt]++;
    if (opt == o.drive) {
      const std::string& v = o.drive_values.at(k);
      const auto eq = v.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == v.size())
        throw Error("--drive " + v + ": expected NAME=PATH");
      DriveInput d;
      d.name = v.substr(0, eq);
      d.path = v.substr(eq + 1);
      drives.push_back(d);
      continue;
    }
    if (opt != o.poses && opt != o.descriptors && opt != o.condition && opt != o.every &&
        opt != o.poses_topic && opt != o.min_distance)
      continue;
    if (drives.empty())
      throw Error(opt->get_name() + " comes before any --drive; it applies to the drive before it");
    DriveInput& d = drives.back();
    auto set_once = [&](std::string& field, const std::string& value) {
      if (!field.empty()) throw Error(opt->get_name() + " given twice for drive '" + d.name + "'");
      field = value;
    };
    if (opt == o.poses) set_once(d.poses, o.poses_values.at(k));
    if (opt == o.descriptors) set_once(d.descriptors, o.descriptors_values.at(k));
    if (opt == o.condition) set_once(d.condition, o.condition_values.at(k));
    if (opt == o.poses_topic) set_once(d.poses_topic, o.poses_topic_values.at(k));
    if (opt == o.min_distance) d.min_distance_m = o.min_distance_values.at(k);
    if (opt == o.every) {
      d.video_step = o.every_values.at(k);
      if (d.video_step < 1) throw Error("--every must be at least 1");
    }
  }
  return drives;
}

struct CommonArgs {
  std::string config;
  std::string correspondences = "positions";
  bool skip_unreadable = false;
  bool external = false;
};

void add_common_options(CLI::App* cmd, CommonArgs& a) {
  cmd->add_option("--config", a.config, "YAML config with descriptor: and map: sections")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--correspondences", a.correspondences,
                  "How new drives are related to the other sequences: positions (nearest frame "
                  "within map.correspondence_radius_m), index (same frame number), none")
      ->check(CLI::IsMember({"positions", "index", "none"}));
  cmd->add_flag("--skip-unreadable", a.skip_unreadable,
                "Skip unreadable or empty images and record them in the map (default: stop "
                "and list them)");
}

// A terminal progress line per drive; quiet in a pipe (apps/progress.hpp).
class DriveProgress {
 public:
  void operator()(const BuildProgress& p) {
    if (!progress_ || p.drive != drive_) {
      if (progress_) progress_->finish();
      drive_ = p.drive;
      progress_ = std::make_unique<Progress>("describing " + drive_);
    }
    progress_->update(p.done, p.total);
  }
  void finish() {
    if (progress_) progress_->finish();
  }

 private:
  std::string drive_;
  std::unique_ptr<Progress> progress_;
};

BuildOptions build_options(const CommonArgs& a, const MapConfig& mc, DriveProgress& progress) {
  BuildOptions o;
  o.correspondences = parse_correspondence_rule(a.correspondences);
  o.radius_m = mc.correspondence_radius_m;
  o.skip_unreadable = a.skip_unreadable;
  o.progress = [&progress](const BuildProgress& p) { progress(p); };
  return o;
}

std::string human_bytes(double b) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB"};
  int u = 0;
  while (b >= 1000 && u < 4) {
    b /= 1000;
    ++u;
  }
  char buf[32];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.1f %s", b, units[u]);
  return buf;
}

void print_sequences(const Map& map, std::size_t first) {
  std::printf("  %-3s %-16s %-12s %9s %9s %5s  %-11s %s\n", "#", "name", "condition", "frames",
              "positions", "times", "source", "skipped");
  for (std::size_t t = first; t < map.sequence_count(); ++t) {
    const Sequence& s = map.sequence(t);
    std::string src = to_string(s.source_kind());
    if (s.source_kind() == SourceKind::Images) src += " " + s.sources().prefix() + "*";
    if (s.source_kind() == SourceKind::Video) src += " " + s.video();
    std::printf("  %-3zu %-16s %-12s %9zu %9zu %5s  %-11s %zu\n", t, s.name().c_str(),
                s.condition().empty() ? "-" : s.condition().c_str(), s.size(), s.known_positions(),
                s.has_timestamps() ? "yes" : "no", src.c_str(), s.skipped().size());
    for (std::size_t k = 0; k < s.skipped().size() && k < 10; ++k)
      std::printf("        skipped %s: %s\n", s.skipped()[k].path.c_str(),
                  s.skipped()[k].problem.c_str());
    if (s.skipped().size() > 10) std::printf("        ... and %zu more\n", s.skipped().size() - 10);
  }
}

void print_places(const Map& map) {
  const MapTopology topo(map);
  std::printf("correspondences: %zu pairs; places: %zu (%zu seen by two or more sequences)\n",
              map.correspondence_count(), topo.place_count(), topo.shared_place_count());
}

// ------------------------------------------------------------------ build-map

struct BuildArgs {
  CommonArgs common;
  DriveOptions drives;
  std::string out;
  std::string name;
  bool force = false;
  bool float16 = false;
  std::size_t pq = 0;
  std::size_t pq_sample = PqTrainOptions{}.sample;
};

// --pq M for descriptors of `spec`: float, and M dividing the dimension.
void check_pq_storage(const DescriptorSpec& spec, std::size_t m, const std::string& out) {
  if (spec.kind != DescriptorKind::Float)
    throw make_error(out, "--pq: PQ codes are for float descriptors; this map's are " +
                              spec.summary());
  if (m > spec.dims || spec.dims % m != 0)
    throw make_error(out, "--pq " + std::to_string(m) + ": " + std::to_string(m) +
                              " blocks do not divide float " + std::to_string(spec.dims) +
                              " (M must divide the dimension)");
}

void run_build(const CLI::App* cmd, BuildArgs& a) {
  const std::vector<DriveInput> drives = collect_drives(cmd, a.drives);
  const MapConfig mc = load_map_config(a.common.config);
  std::error_code ec;
  // Fail before minutes of describing, not after (save_map checks again).
  if (fs::exists(a.out, ec) && !a.force &&
      fs::is_regular_file(fs::path(a.out) / "manifest.yaml", ec))
    throw make_error(a.out, "a map already exists here (--force replaces it)");
  DriveProgress progress;
  const BuildOptions opt = build_options(a.common, mc, progress);
  Map map = [&] {
    if (a.common.external) return build_external_map(drives, opt);
    const Describer describer(load_descriptor_config(a.common.config));
    std::printf("descriptor: %s\n", describer.spec().summary().c_str());
    std::fflush(stdout);
    if (a.pq > 0) check_pq_storage(describer.spec(), a.pq, a.out);  // before hours of describing
    return build_map(describer, drives, opt);
  }();
  progress.finish();
  if (a.float16) map.set_float16(true);
  if (a.pq > 0) {
    std::vector<const DescriptorMatrix*> data;
    for (const auto& s : map.sequences()) data.push_back(&s.descriptors());
    PqTrainOptions po;
    po.subquantizers = a.pq;
    po.sample = a.pq_sample;
    po.progress = [](std::size_t done, std::size_t n) {
      std::fprintf(stderr, "\rPQ codebook: %zu of %zu blocks learnt", done, n);
      if (done == n) std::fprintf(stderr, "\n");
    };
    check_pq_storage(map.descriptor_spec(), a.pq, a.out);
    const auto t0 = std::chrono::steady_clock::now();
    map.set_pq(train_pq(data, po));
    std::printf("PQ codes: %zu bytes a frame (float32: %zu), learnt and encoded in %.1f s\n",
                a.pq, 4 * map.descriptor_spec().dims,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  map.metadata()["name"] =
      a.name.empty() ? fs::path(a.out).lexically_normal().filename().string() : a.name;
  save_map(map, a.out, {a.force});
  std::printf("built map %s: %zu sequences, %zu frames\n", a.out.c_str(), map.sequence_count(),
              map.frame_count());
  print_sequences(map, 0);
  print_places(map);
}

const RegisterCommand build_command("build-map", 20, [](CLI::App& app) {
  auto args = std::make_shared<BuildArgs>();
  auto* cmd = app.add_subcommand("build-map", "Build a map from recorded drives");
  add_common_options(cmd, args->common);
  add_drive_options(cmd, args->drives);
  cmd->add_option("--out", args->out, "Map directory to write")->required();
  cmd->add_option("--name", args->name, "Map name (metadata; default: the folder name)");
  cmd->add_flag("--force", args->force, "Replace an existing map at --out");
  cmd->add_flag("--float16", args->float16,
                "Store float descriptors as float16 (half the size and memory; map format "
                "version 2, which seqloc before it refuses; drives added later are converted)");
  cmd->add_option("--pq", args->pq,
                  "Store float descriptors as product-quantizer codes of M bytes a frame "
                  "(a codebook learnt from the map's drives; M must divide the dimension, e.g. "
                  "64 for 2048-d: 128 times smaller than float32; map format version 3; drives "
                  "added later are encoded with the same codebook)")
      ->check(CLI::Range(1, 4096))
      ->excludes("--float16");
  cmd->add_option("--pq-sample", args->pq_sample,
                  "Vectors the PQ codebook is learnt from (a seeded sample; all when fewer)")
      ->check(CLI::Range(1, 10000000));
  cmd->add_flag("--external", args->common.external,
                "Descriptors computed elsewhere: every drive gives a .npy (--descriptors, or "
                "the drive itself); the map records their kind and size as method 'external'");
  cmd->footer(
      "Example:\n  seqloc build-map --config configs/default.yaml \\\n"
      "    --drive day=synth/day --poses synth/day/poses.csv --condition day \\\n"
      "    --drive night=synth/night --poses synth/night/poses.csv --condition night \\\n"
      "    --out maps/town\n"
      "Nordland-style drives aligned by frame number: --correspondences index.");
  cmd->callback([cmd, args] { run_build(cmd, *args); });
});

// ------------------------------------------------------------------ map add / info

struct AddArgs {
  std::string map;
  CommonArgs common;
  DriveOptions drives;
  bool no_verify = false;
  PublishArgs publish;
  bool no_wait = false;
};

void run_add(const CLI::App* cmd, AddArgs& a) {
  const std::vector<DriveInput> drives = collect_drives(cmd, a.drives);
  const MapConfig mc = load_map_config(a.common.config);
  LoadMapOptions lo;
  lo.verify_checksums = !a.no_verify;
  std::unique_ptr<Describer> describer;
  // One writer at a time, from before the load to after the save, so that two `map add`s at
  // once both land (the second waits and appends to the first one's result).
  const MapWriteLock lock = lock_map(a.map, a.no_wait);
  // A map of external descriptors takes only .npy drives; its config's descriptor section
  // is not about it.
  Map map = load_map(a.map, lo);
  const bool external = map.descriptor_spec().method == "external";
  if (!external) {
    describer = std::make_unique<Describer>(load_descriptor_config(a.common.config));
    const std::string diff = map.descriptor_spec().mismatch(describer->spec());
    if (!diff.empty())
      throw make_error(a.map, "the map's descriptor is not the one the config asks for: " + diff +
                                  " (map vs config)");
  }
  const std::size_t before = map.sequence_count();
  const std::size_t pairs_before = map.correspondence_count();
  DriveProgress progress;
  const BuildOptions opt = build_options(a.common, mc, progress);
  if (external)
    append_external_drives(map, drives, opt);
  else
    append_drives(map, *describer, drives, opt);
  progress.finish();
  SaveMapOptions so;
  so.replace = true;
  so.lock = &lock;
  save_map(map, a.map, so);
  std::printf("appended %zu drive(s) to %s (now %zu sequences, %zu frames; %zu new pairs)\n",
              map.sequence_count() - before, a.map.c_str(), map.sequence_count(), map.frame_count(),
              map.correspondence_count() - pairs_before);
  print_sequences(map, before);
  print_places(map);
  // A published map: the cluster gets the new sequences only.
  if (!a.publish.redis.empty()) publish_map(map, a.map, a.publish);
}

struct InfoArgs {
  std::string map;
  bool no_verify = false;
};

void run_info(const InfoArgs& a) {
  LoadMapOptions lo;
  lo.verify_checksums = !a.no_verify;
  const Map map = load_map(a.map, lo);
  std::printf("map %s (format %d)\n", a.map.c_str(), map_format_version(map));
  for (const auto& [k, v] : map.metadata()) std::printf("  %s: %s\n", k.c_str(), v.c_str());
  const std::string storage =
      map.float16() ? ", stored as float16"
      : map.pq()    ? ", stored as PQ codes of " + std::to_string(map.pq()->subquantizers()) +
                       " bytes"
                    : "";
  std::printf("descriptor: %s%s\n", map.descriptor_spec().summary().c_str(), storage.c_str());
  const PositionFrame& pf = map.position_frame();
  if (pf.kind == PositionKind::LatLon)
    std::printf("positions: lat/lon, east/north metres about %.7f, %.7f\n", pf.origin_lat,
                pf.origin_lon);
  else
    std::printf("positions: %s\n", pf.kind == PositionKind::Metric ? "x/y metres" : "none");
  std::printf("sequences: %zu, frames: %zu\n", map.sequence_count(), map.frame_count());
  print_sequences(map, 0);
  print_places(map);
  std::uint64_t total = 0;
  std::printf("files%s:\n", a.no_verify ? " (sizes checked, checksums not)" : " (verified)");
  for (const MapFile& f : map_files(a.map)) {
    std::printf("  %-40s %12s\n", f.name.c_str(),
                human_bytes(static_cast<double>(f.bytes)).c_str());
    total += f.bytes;
  }
  std::printf("  %-40s %12s\n", "total", human_bytes(static_cast<double>(total)).c_str());
  const double n = static_cast<double>(map.frame_count());
  std::printf("memory: descriptors %s (%s), everything else %s (%.1f bytes per frame)\n",
              human_bytes(static_cast<double>(map.descriptor_bytes())).c_str(),
              is_memory_mapped(map.sequence(0).descriptors()) ? "memory-mapped" : "in memory",
              human_bytes(static_cast<double>(map.metadata_bytes())).c_str(),
              n > 0 ? static_cast<double>(map.metadata_bytes()) / n : 0.0);
}

const RegisterCommand map_command("map", 21, [](CLI::App& app) {
  auto* map = app.add_subcommand("map", "Inspect and extend maps");
  map->require_subcommand(1);

  auto add = std::make_shared<AddArgs>();
  auto* add_cmd = map->add_subcommand("add", "Append drives to a map (atomically)");
  add_cmd->add_option("MAP", add->map, "Map directory")->required();
  add_common_options(add_cmd, add->common);
  add_drive_options(add_cmd, add->drives);
  add_cmd->add_flag("--no-verify", add->no_verify,
                    "Skip the checksums when loading (sizes are always checked)");
  add_publish_options(add_cmd, add->publish, false);
  add_cmd->add_flag("--no-wait", add->no_wait,
                    "Fail at once when another process is writing the map (default: wait)");
  add_cmd->footer(
      "Example:\n  seqloc map add maps/town --config configs/default.yaml \\\n"
      "    --drive fog=synth/fog --poses synth/fog/poses.csv --condition fog");
  add_cmd->callback([add_cmd, add] { run_add(add_cmd, *add); });

  auto info = std::make_shared<InfoArgs>();
  auto* info_cmd =
      map->add_subcommand("info", "Sequences, frames, descriptor, correspondences, size");
  info_cmd->add_option("MAP", info->map, "Map directory")->required();
  info_cmd->add_flag("--no-verify", info->no_verify,
                     "Skip the checksums (sizes are always checked)");
  info_cmd->callback([info] { run_info(*info); });
});

}  // namespace
}  // namespace seqloc::app
