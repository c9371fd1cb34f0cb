// `seqloc calibrate`: chooses the non-match cost m of the graph search from a recorded
// drive, with ground truth (the m of the best accuracy and the range around it) or without
// (from the head costs of the drive played forwards and backwards), and says how it chose.
// The choice is printed, optionally written as JSON and as a copy of the config with the
// new m. The computations are eval/calibrate.hpp's.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "apps/command_registry.hpp"
#include "apps/drive_inputs.hpp"
#include "apps/progress.hpp"
#include "engine/localizer_config.hpp"
#include "engine/query_stream.hpp"
#include "eval/calibrate.hpp"
#include "eval/eval_methods.hpp"
#include "eval/eval_metrics.hpp"
#include "eval/eval_truth.hpp"
#include "io/atomic_file.hpp"
#include "io/error.hpp"

#include <nlohmann/json.hpp>
#include "io/npy.hpp"
#include "maps/map_io.hpp"

namespace seqloc::app {
namespace {

struct CalibrateArgs {
  std::string map, query, config, json, write_config, search = "graph";
  TruthSpec truth;
  bool has_truth = false, no_verify = false;
  RecordedDriveOptions recorded;  // a bag query (drive.bag:/topic)
  double off_map_share = 0.1, tolerance = 0.01;
  std::size_t points = 15, refine = 8;
};

// A number for the report lines: 6 significant digits, "null" when not finite.
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct Spread {
  double p5, median, p95;
};
Spread spread(const std::vector<double>& v) {
  return {percentile(v, 0.05), percentile(v, 0.5), percentile(v, 0.95)};
}

// A copy of the config file with localizer.non_match_cost = m (yaml-cpp drops comments).
void write_config_with_m(const std::string& from, const std::string& to, double m) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(from);
  } catch (const YAML::Exception& e) {
    throw make_error(from, std::string("not valid YAML: ") + e.what());
  }
  root["localizer"]["non_match_cost"] = m;
  YAML::Emitter out;
  out << root;
  write_file_atomically(to, "# written by seqloc calibrate from " + from + "\n" + out.c_str() + "\n");
}

void run_calibrate(CalibrateArgs& a) {
  if (!a.write_config.empty() && a.config.empty())
    throw make_error("--write-config", "needs --config (the file whose copy gets the new m)");
  // The searches of the harness's registry (graph, exact) can be swept.
  const EvalMethod* swept = nullptr;
  for (const EvalMethod& m : eval_methods())
    if (m.name == a.search && m.search) swept = &m;
  if (!swept)
    throw make_error("--search", "must be one of " +
                                     eval_method_names([](const EvalMethod& m) { return m.search.has_value(); }) +
                                     ", not '" + a.search + "'");
  const DriveInputs in = load_drive_inputs(a.config, a.map, a.query, !a.no_verify, a.recorded);
  const LocalizerConfig& cfg = in.config;
  const Map& map = in.map;
  const DescriptorMatrix& queries = in.queries;
  std::printf("%zu queries against %zu frames; configured m = %s\n", queries.rows(),
              map.frame_count(), num(cfg.search.non_match_cost).c_str());

  nlohmann::ordered_json js = {
      {"map", a.map}, {"query", a.query}, {"configured_m", cfg.search.non_match_cost}};
  double chosen = 0;

  // Without truth (always computed: with truth it shows what the blind choice would give).
  std::printf("\nwithout ground truth: head costs of the drive forwards (on the map) and "
              "backwards (the search cannot follow the map backwards: off the map), every node "
              "kept real\n");
  const HeadCostSamples samples = head_cost_samples(map, queries, cfg);
  const BlindChoice blind = choose_m_without_truth(samples.on, samples.off, a.off_map_share);
  const Spread on = spread(samples.on), off = spread(samples.off);
  std::printf("  on-map  head cost: p5 %s  median %s  p95 %s\n", num(on.p5).c_str(),
              num(on.median).c_str(), num(on.p95).c_str());
  std::printf("  off-map head cost: p5 %s  median %s  p95 %s\n", num(off.p5).c_str(),
              num(off.median).c_str(), num(off.p95).c_str());
  std::printf("  separation P(on-map cost < off-map cost) = %.3f (1 = clean, 0.5 = m cannot "
              "tell them apart)\n",
              blind.separation);
  std::printf("  expected off-map share pi = %s (--off-map-share): J(m) = (1 - pi) * "
              "share of on-map costs <= m + pi * share of off-map costs > m\n",
              num(a.off_map_share).c_str());
  std::printf("  J is largest (%.4f) at m = %s: %.1f%% of on-map nodes stay real, %.1f%% of "
              "off-map nodes are hidden\n",
              blind.at.objective, num(blind.m).c_str(), 100 * blind.at.answered_on,
              100 * blind.at.hidden_off);
  js["without_truth"] = {{"m", blind.m},
                         {"off_map_share", a.off_map_share},
                         {"objective", blind.at.objective},
                         {"separation", blind.separation},
                         {"on_map_answered", blind.at.answered_on},
                         {"off_map_hidden", blind.at.hidden_off},
                         {"on_map_cost", {{"p5", on.p5}, {"median", on.median}, {"p95", on.p95}}},
                         {"off_map_cost", {{"p5", off.p5}, {"median", off.median}, {"p95", off.p95}}}};
  chosen = blind.m;

  if (a.has_truth) {
    const GroundTruth gt = load_ground_truth(a.truth, map, queries.rows(), in.query_images);
    std::printf("\nwith ground truth (%s, %zu of %zu queries with a match): the %s search re-run "
                "per m, accuracy by paper 001's rule\n",
                gt.rule.c_str(), gt.queries_with_match(), gt.queries(), a.search.c_str());
    TruthCalibrationOptions o;
    o.points = a.points;
    o.refine_points = a.refine;
    o.tolerance = a.tolerance;
    o.search = *swept->search;
    TruthCalibration t;
    {
      Progress progress("  runs");
      t = calibrate_with_truth(map, queries, cfg, gt, o,
                               [&](std::size_t done, std::size_t total) { progress.update(done, total); });
    }
    std::printf("  %12s  %8s\n", "m", "accuracy");
    for (std::size_t i = 0; i < t.curve.points.size(); ++i)
      std::printf("  %12s  %8.4f%s\n", num(t.curve.points[i].m).c_str(),
                  t.curve.points[i].counts.accuracy(), i == t.curve.best ? "  <- best" : "");
    const double blind_acc =
        search_accuracy_over_m(map, queries, cfg, gt, {blind.m}, o.search).best_accuracy();
    std::printf("  best accuracy %.4f at m = %s (the first of the grid when tied); accuracy "
                "within %s of it for m in [%s, %s]\n",
                t.range.best_accuracy, num(t.range.best_m).c_str(), num(t.tolerance).c_str(),
                num(t.range.low).c_str(), num(t.range.high).c_str());
    std::printf("  the configured m = %s gives %.4f; the choice without truth (m = %s) gives %.4f\n",
                num(t.configured_m).c_str(), t.configured_accuracy, num(blind.m).c_str(), blind_acc);
    nlohmann::ordered_json curve = nlohmann::ordered_json::array();
    for (const auto& p : t.curve.points) curve.push_back({p.m, p.counts.accuracy()});
    js["with_truth"] = {{"truth", gt.rule},
                        {"search", a.search},
                        {"m", t.range.best_m},
                        {"accuracy", t.range.best_accuracy},
                        {"range", {t.range.low, t.range.high}},
                        {"tolerance", t.tolerance},
                        {"configured_accuracy", t.configured_accuracy},
                        {"without_truth_accuracy", blind_acc},
                        {"runs", t.runs},
                        {"curve", curve}};
    chosen = t.range.best_m;
  }
  js["chosen_m"] = chosen;
  js["chosen_by"] = a.has_truth ? "ground truth" : "head costs without truth";
  std::printf("\nchosen m = %s (%s)\n", num(chosen).c_str(),
              a.has_truth ? "the best accuracy on the ground truth"
                          : "the largest expected accuracy without ground truth");
  if (!a.json.empty()) {
    write_file_atomically(a.json, js.dump(2) + "\n");
    std::printf("wrote %s\n", a.json.c_str());
  }
  if (!a.write_config.empty()) {
    write_config_with_m(a.config, a.write_config, chosen);
    load_localizer_config(a.write_config);  // the copy must load as the original did
    std::printf("wrote %s (localizer.non_match_cost = %s)\n", a.write_config.c_str(), num(chosen).c_str());
  }
}

const RegisterCommand calibrate_command("calibrate", 45, [](CLI::App& app) {
  auto a = std::make_shared<CalibrateArgs>();
  auto* cmd = app.add_subcommand("calibrate", "Choose the non-match cost m from a recorded drive");
  cmd->add_option("--map", a->map, "Map directory")->required();
  cmd->add_option("--query", a->query,
                  "The drive: images (folder or list), a video, a ROS bag topic "
                  "(drive.bag:/topic) or descriptors (.npy)")
      ->required();
  cmd->add_option("--config", a->config, "Localizer YAML config (default: built-in defaults)");
  auto* gt = cmd->add_option("--gt", a->truth.source,
                             "Ground truth (as seqloc eval: align:T, names, a matching-set CSV or a "
                             "query pose CSV); without it m is chosen from the costs alone");
  cmd->add_option("--gt-radius", a->truth.radius, "Metres for a pose CSV or names")->capture_default_str();
  cmd->add_option("--gt-sequence", a->truth.sequence, "Map sequence of align / CSV indices");
  cmd->add_flag("--gt-places", a->truth.places, "Widen the truth to every frame of the same place");
  cmd->add_option("--off-map-share", a->off_map_share,
                  "Without truth: the expected share of queries the map does not cover")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--search", a->search, "Search swept with truth: graph or exact")->capture_default_str();
  cmd->add_option("--points", a->points, "Coarse grid of m (runs)")->capture_default_str();
  cmd->add_option("--refine", a->refine, "Runs between the best point's neighbours")->capture_default_str();
  cmd->add_option("--tolerance", a->tolerance, "Accuracy range around the best")->capture_default_str();
  cmd->add_option("--json", a->json, "Write the choice and the curve as JSON");
  cmd->add_option("--write-config", a->write_config, "Write a copy of --config with the chosen m");
  cmd->add_flag("--no-verify", a->no_verify, "Skip the map's checksums");
  add_recording_options(cmd, a->recorded);
  cmd->callback([a, gt] {
    a->has_truth = gt->count() > 0;
    run_calibrate(*a);
  });
});

}  // namespace
}  // namespace seqloc::app
