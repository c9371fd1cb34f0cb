// `seqloc bench ros` (built with ROS): seqloc_node's added latency per image over the
// Localizer's own time, and its drops, with images published at a camera's rate (default
// 64x32 Nordland winter images at 30 Hz against the Nordland summer map) on localhost
// (ros/node_bench.hpp). Targets (issue 14): median added latency <= 1 ms, no dropped image.
// Informational like every suite: the command exits 0 whenever the run completed.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "apps/command_registry.hpp"
#include "bench/bench_harness.hpp"
#include "features/describer.hpp"
#include "features/descriptor_config.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"
#include "maps/build.hpp"
#include "maps/map_config.hpp"
#include "maps/map_io.hpp"
#include "ros/node_bench.hpp"

namespace seqloc::app {
namespace {

namespace fs = std::filesystem;

struct BenchRosArgs {
  std::string map, query, config, json, node, csv;
  double rate = 30, scale = 1;
  std::size_t frames = 900;
  int queue_size = 1;
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

void run_bench_ros(const BenchRosArgs& a) {
  const std::string data =
      std::string(SEQLOC_SOURCE_DIR) + "/../shared/data/nordland_summer_winter";
  std::random_device rd;
  const fs::path work = fs::temp_directory_path() / ("seqloc-bench-ros-" + std::to_string(rd()));
  fs::create_directories(work);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{work};
  const std::string config =
      a.config.empty() ? std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml" : a.config;
  std::string map = a.map;
  if (map.empty()) {
    // The Nordland summer map, built here as `seqloc build-map` builds it.
    std::printf("building the Nordland summer map from %s/summer ...\n", data.c_str());
    std::fflush(stdout);
    const Describer d(load_descriptor_config(config));
    DriveInput in;
    in.name = "summer";
    in.path = data + "/summer";
    BuildOptions bo;
    bo.radius_m = load_map_config(config).correspondence_radius_m;
    Map m = build_map(d, {in}, bo);
    map = (work / "map").string();
    save_map(m, map, {});
  }
  ros1::NodeBenchOptions o;
  o.map = map;
  o.config = config;
  o.images = resolve_images(a.query.empty() ? data + "/winter" : a.query);
  o.node_binary = a.node.empty() ? std::string(SEQLOC_NODE_BINARY) : a.node;
  o.work_dir = work.string();
  o.rate_hz = a.rate;
  o.frames = a.frames;
  o.queue_size = a.queue_size;
  o.scale = a.scale;
  const MachineInfo machine = describe_machine();
  std::printf("%s\n", machine_line(machine).c_str());
  std::printf("%s: %zu images at %.0f Hz into a queue of %d, map %s ...\n", o.node_binary.c_str(),
              o.frames, o.rate_hz, o.queue_size, map.c_str());
  std::fflush(stdout);
  const ros1::NodeBenchResult r = ros1::run_node_bench(o);

  const double added_med = quantile(r.added_ms, 0.5);
  std::printf(
      "images %s, sent %zu (%.1f Hz achieved), answered %zu, dropped %zu (%zu before the "
      "node's queue), failed %zu\n",
      r.image_size.c_str(), r.sent, r.achieved_rate_hz, r.answered, r.dropped,
      r.dropped_before_queue, r.failed);
  std::printf("%-34s %9s %9s %9s\n", "per image (ms)", "median", "p95", "p99");
  auto row = [&](const char* what, const std::vector<double>& v) {
    std::printf("%-34s %9.3f %9.3f %9.3f\n", what, quantile(v, 0.5), quantile(v, 0.95),
                quantile(v, 0.99));
  };
  row("image published -> Match heard", r.latency_ms);
  row("Localizer's own time (baseline)", r.localize_ms);
  row("added by the node and transport", r.added_ms);
  const bool latency_ok = added_med <= 1.0;
  const bool drops_ok = r.dropped == 0 && r.answered == r.sent;
  std::printf("target: median added latency <= 1 ms: %.3f ms  %s\n", added_med,
              latency_ok ? "PASS" : "MISS");
  std::printf("target: no dropped image at %.0f Hz: %zu dropped, %zu of %zu answered  %s\n",
              o.rate_hz, r.dropped, r.answered, r.sent, drops_ok ? "PASS" : "MISS");
  if (!a.csv.empty()) {
    std::ofstream out(a.csv);
    out << "query,latency_ms,localize_ms,added_ms\n";
    for (std::size_t i = 0; i < r.added_ms.size(); ++i)
      out << r.query[i] << "," << r.latency_ms[i] << "," << r.localize_ms[i] << "," << r.added_ms[i]
          << "\n";
    if (!out) throw make_error(a.csv, "cannot write");
    std::printf("wrote %s\n", a.csv.c_str());
  }
  if (!a.json.empty()) {
    auto quantiles = [](const std::vector<double>& v) {
      nlohmann::ordered_json q;
      q["median"] = json_number(quantile(v, 0.5));
      q["p95"] = json_number(quantile(v, 0.95));
      q["p99"] = json_number(quantile(v, 0.99));
      return q;
    };
    nlohmann::ordered_json j;
    j["suite"] = "ros";
    j["machine"] = machine_json(machine);
    j["node"] = o.node_binary;
    j["images"] = r.image_size;
    j["rate_hz"] = json_number(o.rate_hz);
    j["achieved_rate_hz"] = json_number(r.achieved_rate_hz);
    j["queue_size"] = o.queue_size;
    j["sent"] = r.sent;
    j["answered"] = r.answered;
    j["dropped"] = r.dropped;
    j["dropped_before_queue"] = r.dropped_before_queue;
    j["latency_ms"] = quantiles(r.latency_ms);
    j["localize_ms"] = quantiles(r.localize_ms);
    j["added_ms"] = quantiles(r.added_ms);
    j["targets"] = {{"added_median_ms_at_most_1", latency_ok}, {"no_drops", drops_ok}};
    write_json_file(a.json, j);
    std::printf("wrote %s\n", a.json.c_str());
  }
}

const RegisterCommand bench_ros_command("bench-ros", 95, [](CLI::App& app) {
  auto* bench = app.get_subcommand("bench");
  auto a = std::make_shared<BenchRosArgs>();
  auto* cmd = bench->add_subcommand(
      "ros", "seqloc_node on a ROS master of its own: added latency per image and drops at 30 Hz");
  cmd->add_option("--map", a->map, "Map (default: Nordland summer of ../shared/data, built here)");
  cmd->add_option("--query", a->query, "Query images, folder or list (default: Nordland winter)");
  cmd->add_option("--config", a->config, "Localizer config (default: configs/default.yaml)");
  cmd->add_option("--rate", a->rate, "Images per second (default 30)")->check(CLI::PositiveNumber);
  cmd->add_option("--frames", a->frames, "Images to publish (default 900: 30 s at 30 Hz)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--queue-size", a->queue_size, "The node's ~queue_size (default 1)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--scale", a->scale,
                  "Resize the query images by this factor before publishing (default 1; e.g. 10 "
                  "for 640x320 camera-sized messages)")
      ->check(CLI::Range(0.01, 64.0));
  cmd->add_option("--json", a->json, "Write the numbers as JSON");
  cmd->add_option(
      "--csv", a->csv,
      "Write every answered image's times as CSV (query,latency_ms,localize_ms,added_ms)");
  cmd->add_option("--node", a->node,
                  "The seqloc_node program to run (default: the one built with this seqloc), "
                  "e.g. another build's, to compare two in the same conditions")
      ->check(CLI::ExistingFile);
  cmd->callback([a] { run_bench_ros(*a); });
});

}  // namespace
}  // namespace seqloc::app
