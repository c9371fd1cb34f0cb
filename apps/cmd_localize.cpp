// `seqloc localize`: a query stream against a map (or a precomputed cost matrix), one
// results line per frame as it arrives, then the final path.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <opencv2/core.hpp>

#include "apps/command_registry.hpp"
#include "engine/localizer.hpp"
#include "engine/query_stream.hpp"
#include "eval/eval_truth.hpp"
#include "io/error.hpp"
#include "maps/map_io.hpp"
#include "maps/positions.hpp"
#include "runs/online_run.hpp"
#include "runs/results.hpp"
#include "runs/run_picture.hpp"

namespace seqloc::app {
namespace {

namespace fs = std::filesystem;

struct LocalizeArgs {
  std::string map, query, config, out, final_path, matrix, picture, truth, matrix_kind = "cost";
  double truth_radius = 10.0;
  std::size_t every = 1;
  RecordedDriveOptions recorded;  // a bag query: --poses-topic, --min-distance
  bool no_verify = false;
  bool strict = false;
};

std::string default_final(const std::string& out) {
  const auto dot = out.rfind(".csv");
  return (dot != std::string::npos && dot + 4 == out.size() ? out.substr(0, dot) : out) +
         ".final.csv";
}

bool same_output(const std::string& a, const std::string& b) {
  if (a == b) return true;
  if (a == "-" || b == "-") return false;
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

void run_localize(const LocalizeArgs& a) {
  // Everything that can be checked before the run is checked before it.
  if (!(a.truth_radius > 0) || !std::isfinite(a.truth_radius))
    throw Error("--truth-radius " + std::to_string(a.truth_radius) +
                ": expected a finite number of metres > 0");
  const std::string final_file = a.final_path.empty() ? default_final(a.out) : a.final_path;
  if (same_output(a.out, final_file))
    throw Error("--final " + final_file + " is the --out file; the final path needs a file of its own");
  if (!a.picture.empty()) {
    check_picture_path(a.picture);
    if (same_output(a.picture, a.out) || same_output(a.picture, final_file))
      throw Error("--picture " + a.picture + " is one of the results files");
  }
  const LocalizerConfig cfg = load_localizer_config(a.config);
  std::unique_ptr<Map> map;
  std::unique_ptr<Localizer> loc;
  std::unique_ptr<FrameSource> stream;
  std::vector<std::string> names;
  if (!a.matrix.empty()) {
    if (!a.map.empty() || !a.query.empty())
      throw Error("--matrix replaces --map and --query; give one or the other");
    const auto kind =
        a.matrix_kind == "similarity" ? MatrixCosts::Values::Similarity : MatrixCosts::Values::Cost;
    loc = std::make_unique<Localizer>(MatrixCosts::load(a.matrix, kind), cfg);
    names = {"matrix"};
    std::printf("localizing %zu queries of %s against %u references\n", loc->matrix_rows(),
                a.matrix.c_str(), loc->layout().sequence_length(0));
  } else {
    if (a.map.empty() || a.query.empty()) throw Error("give --map and --query (or --matrix)");
    LoadMapOptions opt;
    opt.verify_checksums = !a.no_verify;
    map = std::make_unique<Map>(load_map(a.map, opt));
    loc = std::make_unique<Localizer>(*map, cfg);
    for (const auto& s : map->sequences()) names.push_back(s.name());
    stream = open_query_stream(a.query, std::cin, a.every, a.recorded);
    std::printf("localizing %s against %s (%zu sequences, %zu frames)\n", a.query.c_str(),
                a.map.c_str(), map->sequence_count(), map->frame_count());
    std::printf("candidate index: %s\n", loc->candidate_index_name().c_str());
  }
  std::fflush(stdout);
  // The same ground truth by positions as `seqloc eval` (eval/eval_truth.hpp).
  std::unique_ptr<StreamPositionTruth> truth;
  if (!a.truth.empty()) {
    if (!map) throw Error("--truth-poses needs a map with positions");
    truth = std::make_unique<StreamPositionTruth>(a.truth, *map, a.truth_radius);
  }
  OnlineRun run(a.out, final_file, names);
  std::unique_ptr<RunPicture> picture;
  if (!a.picture.empty()) {
    loc->record_explored(true);
    picture = std::make_unique<RunPicture>(loc->layout().sequence_length(0));
  }
  std::size_t correct = 0;
  auto account = [&](const LocalizeResult& r, double us) {
    std::vector<PathEntry> committed = loc->take_final_path();
    const std::size_t q = run.answered(r, us, committed);
    if (truth) correct += truth->correct(q, r.matched, r.match);
    if (picture) {
      picture->add_query(q, loc->last_costs(), loc->last_explored());
      for (const PathEntry& e : committed) picture->add_path(e);
    }
  };
  auto fail = [&](const std::string& why) {
    const std::size_t q = run.failed();
    std::fprintf(stderr, "warning: query %zu not answered (hidden): %s\n", q, why.c_str());
  };
  using Clock = std::chrono::steady_clock;
  auto micros = [](Clock::time_point t0) {
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  };
  if (stream) {
    QueryFrame f;
    while (true) {
      try {
        if (!stream->next(f)) break;
      } catch (const FrameError& e) {
        if (a.strict) throw;
        fail(e.what());
        continue;
      }
      const auto t0 = Clock::now();
      LocalizeResult r;
      if (f.descriptors) {
        r = loc->localize(*f.descriptors, f.row);
      } else {
        // A frame the describer cannot take (empty, an unsupported depth or channel count)
        // is one bad frame, not the end of the drive.
        try {
          r = loc->localize(f.image);
        } catch (const Error& e) {
          if (a.strict) throw make_error(f.name, e.what());
          fail(f.name + ": " + e.what());
          continue;
        } catch (const cv::Exception& e) {
          if (a.strict) throw make_error(f.name, std::string("cannot describe: ") + e.err);
          fail(f.name + ": cannot describe: " + e.err);
          continue;
        }
      }
      account(r, micros(t0));
    }
  } else {
    for (std::size_t q = 0; q < loc->matrix_rows(); ++q) {
      const auto t0 = Clock::now();
      const LocalizeResult r = loc->localize_next_row();
      account(r, micros(t0));
    }
  }
  std::vector<PathEntry> rest = loc->finish();
  run.finish(rest);
  if (picture)
    for (const PathEntry& e : rest) picture->add_path(e);
  const std::size_t n = run.frames();
  if (n == 0) throw Error("the query stream had no frames");
  const std::size_t hidden = n - run.matched();
  std::printf("%zu queries: %zu matched, %zu hidden, %zu relocalizations\n", n, run.matched(),
              hidden, run.relocalizations());
  if (run.failures() > 0)
    std::printf("%zu frame(s) could not be read or described: answered hidden (warnings above)\n",
                run.failures());
  const std::size_t answered = n - run.failures();
  if (loc->index_unavailable() > 0)
    std::printf("%zu queries found the candidate index unavailable (answered without candidates)\n",
                loc->index_unavailable());
  std::printf(
      "time per query (describe + search, image decoding excluded): median %.1f us, p95 %.1f us, "
      "p99 %.1f us; "
      "%.1f cost evaluations a query\n",
      run.micros().median(), run.micros().p95(), run.micros().p99(),
      answered ? static_cast<double>(run.evaluations()) / static_cast<double>(answered) : 0.0);
  if (!a.truth.empty())
    std::printf(
        "accuracy online (a match within %.0f m, or no match where the map has no frame "
        "that near): %.4f\n",
        a.truth_radius, static_cast<double>(correct) / static_cast<double>(n));
  std::printf("wrote %s (online answers) and %s (final path)\n", a.out.c_str(), final_file.c_str());
  if (picture) {
    picture->write(a.picture);
    std::printf(
        "wrote %s: sequence 0's cost matrix (dark = alike), explored nodes blue, "
        "final path red (orange = hidden)%s\n",
        a.picture.c_str(),
        picture->queries_per_row() > 1
            ? (", " + std::to_string(picture->queries_per_row()) + " queries a row").c_str()
            : "");
  }
}

const RegisterCommand localize_command("localize", 40, [](CLI::App& app) {
  auto a = std::make_shared<LocalizeArgs>();
  auto* cmd = app.add_subcommand("localize", "Localize a query stream against a map, online");
  cmd->add_option("--map", a->map, "Map directory (seqloc build-map)");
  cmd->add_option(
      "--query", a->query,
      "Image folder, image list, video file, ROS bag topic (drive.bag:/topic), - (paths "
      "on stdin), camera:N, or .npy");
  cmd->add_option("--matrix", a->matrix,
                  "Instead of --map/--query: a precomputed matrix (.npy or 'rows cols' text)");
  cmd->add_option("--matrix-values", a->matrix_kind, "cost (default) or similarity (1 - s)")
      ->check(CLI::IsMember({"cost", "similarity"}));
  cmd->add_option("--config", a->config, "YAML config (configs/default.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Results CSV (- = standard output)")->required();
  cmd->add_option("--final", a->final_path, "Final path CSV (default: OUT.final.csv)");
  cmd->add_option("--picture", a->picture, "PNG of the explored nodes and the final path");
  cmd->add_option(
      "--truth-poses", a->truth,
      "Query poses CSV (frame,x,y...): prints the accuracy against the map's positions");
  cmd->add_option("--truth-radius", a->truth_radius, "Metres for --truth-poses (default 10)");
  cmd->add_option("--every", a->every, "Keep every k-th frame of a video, camera or bag")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--poses-topic", a->recorded.poses_topic,
                  "Bag query: the bag's topic of positions (for --min-distance)");
  cmd->add_option("--min-distance", a->recorded.min_distance_m,
                  "Bag query with positions: keep a frame only this many metres after the last")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-verify", a->no_verify, "Skip the map's full checksums (sizes still checked)");
  cmd->add_flag("--strict", a->strict,
                "Stop at the first frame that cannot be read or described (default: answer it "
                "hidden, warn on stderr, go on)");
  cmd->callback([a] { run_localize(*a); });
});

}  // namespace
}  // namespace seqloc::app
