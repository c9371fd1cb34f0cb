// `seqloc fabmap train`: a FAB-MAP 2.0 model (vocabularies per channel, Chow-Liu tree,
// new-place samples) from training images.
// `seqloc fabmap eval`: the model against a map's images and a query drive, with the
// harness's metrics; optionally the -log p cost matrix for `seqloc localize --matrix`.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "apps/command_registry.hpp"
#include "apps/drive_inputs.hpp"
#include "apps/map_lock_cli.hpp"
#include "apps/progress.hpp"
#include "eval/eval_fabmap.hpp"
#include "eval/eval_metrics.hpp"
#include "eval/eval_truth.hpp"
#include "fabmap/model.hpp"
#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"
#include "io/npy.hpp"
#include "maps/map_io.hpp"

namespace seqloc::app {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// One progress line per stage.
struct StageProgress {
  std::unique_ptr<Progress> line;
  std::string stage;
  void operator()(const std::string& s, std::size_t done, std::size_t total) {
    if (s != stage) {
      line = std::make_unique<Progress>(s);
      stage = s;
    }
    line->update(done, total);
  }
};

struct TrainArgs {
  std::vector<std::string> images;
  std::string config, out;
};

void run_train(const TrainArgs& a) {
  const fabmap::FabMapConfig cfg = fabmap::load_fabmap_config(a.config);
  std::vector<std::string> paths;
  for (const auto& dir : a.images) {
    const auto p = resolve_images(dir);
    if (p.empty()) throw make_error(dir, "no images");
    paths.insert(paths.end(), p.begin(), p.end());
  }
  std::printf("training FAB-MAP on %zu images (%s, upscale %.2g, %zu channel(s))\n", paths.size(),
              to_string(cfg.features.type).c_str(), cfg.features.upscale, cfg.channels.size());
  auto progress = std::make_shared<StageProgress>();
  const auto t0 = Clock::now();
  const fabmap::FabMapModel model = fabmap::train_fabmap_model(
      paths, cfg,
      [progress](const std::string& s, std::size_t d, std::size_t t) { (*progress)(s, d, t); });
  progress->line.reset();
  const double secs = since(t0);
  for (std::size_t c = 0; c < model.channels.size(); ++c)
    std::printf("  channel %-22s threshold %-8g %6zu words, %.1f keypoints per image\n",
                model.channels[c].channel.name().c_str(), model.channels[c].threshold,
                model.channels[c].vocabulary.size(), model.training_words_per_image[c]);
  std::printf("  Chow-Liu tree over %zu stacked words from %zu bags; %zu new-place samples\n",
              model.words(), model.tree.training_bags, model.samples.size());
  std::printf("  word density of the training bags: %.4f\n",
              fabmap::mean_density(model.samples, model.words()));
  {
    // A model saved into a map's folder is part of that map's next version: written under
    // the map's writer lock, so that a `map add` saving meanwhile does not drop it.
    const std::filesystem::path folder = std::filesystem::path(a.out).parent_path();
    std::error_code ec;
    MapWriteLock lock;
    if (!folder.empty() && std::filesystem::is_regular_file(folder / "manifest.yaml", ec))
      lock = lock_map(folder.string(), false);
    model.save(a.out);
  }
  std::printf("trained in %.1f s; wrote %s\n", secs, a.out.c_str());
}

struct EvalArgs {
  std::string model, map, query, config, answers, matrix;
  TruthSpec truth;
  int group = 0, min_count = 0;
  bool motion = false;
  std::size_t k = 20;
  RecordedDriveOptions recorded;  // a bag query (drive.bag:/topic)
};

void run_eval(const EvalArgs& a) {
  fabmap::FabMapConfig cfg = fabmap::load_fabmap_config(a.config);
  if (a.group > 0) cfg.grouping.size = static_cast<std::size_t>(a.group);
  if (a.min_count > 0) cfg.grouping.min_count = static_cast<std::uint32_t>(a.min_count);
  if (a.motion) cfg.motion = true;
  cfg.validate(a.config + ": fabmap");
  const fabmap::FabMapModel model = fabmap::FabMapModel::load(a.model, &cfg);
  const Map map = load_map(a.map);
  auto progress = std::make_shared<StageProgress>();
  auto report = [progress](const std::string& s, std::size_t d, std::size_t t) {
    (*progress)(s, d, t);
  };
  const auto t0 = Clock::now();
  const auto map_words = fabmap_map_words(model, map, report);
  progress->stage.clear();
  // The query drive through the frame source of every query: folder, list, video, bag topic.
  std::istringstream no_input;
  const auto stream = open_query_stream(a.query, no_input, a.recorded.every, a.recorded);
  std::vector<std::string> queries;
  const auto query_words = fabmap_stream_words(model, *stream, a.query, report, &queries);
  progress->line.reset();
  if (queries.empty()) throw make_error(a.query, "no query frames");
  const GroundTruth truth = load_ground_truth(a.truth, map, queries.size(), queries);
  const double describe = since(t0);
  FabMapRunStats stats;
  const MethodRun run = run_fabmap_words(map, map_words, query_words, model, cfg, a.k, &stats);

  std::vector<std::vector<FrameRef>> ranked;
  for (const auto& r : run.ranked) {
    ranked.emplace_back();
    for (const auto& m : r) ranked.back().push_back(m.ref);
  }
  const auto recall = recall_at_n(truth, ranked, {1, 5, 10, 20}, NoTruthRule::Drop);
  const AccuracyCurve acc = accuracy_sweep(truth, run.best, sweep_thresholds(run.best, 200));
  const PRCurve pr = precision_recall(truth, run.best);
  const PRCurve alo = at_least_one_pr(truth, run.ranked);
  const TimeStats ts = time_stats(run.seconds);
  std::printf("fabmap: %zu queries, %zu places (group %zu, min count %u%s), %zu words\n",
              queries.size(), stats.places, cfg.grouping.size, cfg.grouping.min_count,
              cfg.motion ? ", motion model" : "", model.words());
  std::printf("  words per bag: queries %.1f, places %.1f; index entries visited per query %.0f\n",
              stats.mean_query_words, stats.mean_place_words, stats.postings_per_query);
  std::printf("  R@1 %.3f  R@5 %.3f  R@10 %.3f  R@20 %.3f\n", recall[0], recall[1], recall[2],
              recall[3]);
  std::printf("  best accuracy %.3f (at -log p <= %.3g)  PR AUC %.3f  R@100%%P %.3f\n",
              acc.best_accuracy(), acc.best_m(), pr.auc, pr.recall_at_full_precision);
  std::printf("  at least one (top %zu): AUC %.3f  R@100%%P %.3f\n", a.k, alo.auc,
              alo.recall_at_full_precision);
  std::printf(
      "  inference ms per query: median %.3f  p95 %.3f  mean %.3f; words %.1f ms per image\n",
      ts.median * 1e3, ts.p95 * 1e3, ts.mean * 1e3,
      describe / static_cast<double>(map_words.size() + query_words.size()) * 1e3);
  if (!a.answers.empty()) {
    std::string text = "query,sequence,frame,score,correct\n";
    for (std::size_t q = 0; q < run.best.size(); ++q) {
      const Answer& b = run.best[q];
      bool correct = false;
      for (const FrameRef& f : truth.matches[q]) correct = correct || f == b.match;
      text += std::to_string(q) + "," + map.sequence(b.match.sequence).name() + "," +
              std::to_string(b.match.frame) + "," + std::to_string(b.score) + "," +
              (correct ? "1" : "0") + "\n";
    }
    write_file_atomically(a.answers, text);
    std::printf("wrote %s\n", a.answers.c_str());
  }
  if (!a.matrix.empty()) {
    const std::vector<float> m = fabmap_cost_matrix(map, map_words, query_words, model, cfg);
    write_npy_matrix(a.matrix, m.data(), queries.size(), map.frame_count());
    std::printf("wrote %s: %zu x %zu costs (-log p), for seqloc localize --matrix\n",
                a.matrix.c_str(), queries.size(), map.frame_count());
  }
}

const RegisterCommand fabmap_command("fabmap", 65, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("fabmap", "FAB-MAP 2.0 baseline: train a model, evaluate it");
  cmd->require_subcommand(1);

  auto t = std::make_shared<TrainArgs>();
  auto* train = cmd->add_subcommand("train", "Train vocabularies and the Chow-Liu tree");
  train->add_option("--images", t->images, "Image folder or list file (repeatable)")->required();
  train->add_option("--config", t->config, "YAML config with a fabmap section")
      ->required()
      ->check(CLI::ExistingFile);
  train->add_option("--out", t->out, "Model file to write")->required();
  train->footer(
      "Example:\n  seqloc fabmap train --images ../shared/data/corridor/ref "
      "--config configs/fabmap.yaml --out corridor.fabmap");
  train->callback([t] { run_train(*t); });

  auto e = std::make_shared<EvalArgs>();
  auto* ev = cmd->add_subcommand("eval", "Evaluate a model on a map's images and a query drive");
  ev->add_option("--model", e->model, "Model file (fabmap train)")
      ->required()
      ->check(CLI::ExistingFile);
  ev->add_option("--map", e->map, "Map directory built from images, a video or a bag")->required();
  ev->add_option("--query", e->query,
                 "Query images (folder or list), a video or a ROS bag topic (drive.bag:/topic)")
      ->required();
  ev->add_option("--config", e->config, "YAML config with a fabmap section")
      ->required()
      ->check(CLI::ExistingFile);
  ev->add_option("--gt", e->truth.source, "Ground truth as in seqloc eval (align:T or a CSV)")
      ->capture_default_str();
  ev->add_option("--gt-sequence", e->truth.sequence, "Map sequence of align / CSV indices");
  ev->add_option("--group", e->group, "Override fabmap.grouping.size");
  ev->add_option("--min-count", e->min_count, "Override fabmap.grouping.min_count");
  ev->add_flag("--motion", e->motion, "Turn on fabmap.motion (FAB-MAP's simple motion model)");
  ev->add_option("--k", e->k, "Ranked places per query")->capture_default_str();
  ev->add_option("--answers", e->answers, "Write the best answer per query to this CSV");
  ev->add_option("--matrix", e->matrix,
                 "Write the -log p cost matrix (.npy) for localize --matrix");
  add_recording_options(ev, e->recorded);
  ev->callback([e] { run_eval(*e); });
});

}  // namespace
}  // namespace seqloc::app
