// `seqloc localize`: a query stream against a map (or a precomputed cost matrix), one
// results line per frame as it arrives, then the final path.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/command_registry.hpp"
#include "engine/localizer.hpp"
#include "engine/query_stream.hpp"
#include "engine/results.hpp"
#include "features/error.hpp"
#include "maps/map_io.hpp"
#include "maps/positions.hpp"

namespace seqloc::app {
namespace {

struct LocalizeArgs {
  std::string map, query, config, out, final_path, matrix, picture, truth, matrix_kind = "cost";
  double truth_radius = 10.0;
  std::size_t every = 1;
  bool no_verify = false;
};

std::string default_final(const std::string& out) {
  const auto dot = out.rfind(".csv");
  return (dot != std::string::npos && dot + 4 == out.size() ? out.substr(0, dot) : out) +
         ".final.csv";
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  return v[k];
}

// Ground truth from the query's poses: a map frame within `radius` metres is the place;
// a query with no map frame that near has no match (then only "hidden" is right).
struct Truth {
  std::vector<Position> query;
  double radius;
  bool correct(const Map& map, std::size_t q, const LocalizeResult& r) const {
    if (q >= query.size() || !query[q].known()) return false;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t t = 0; t < map.sequence_count(); ++t)
      for (std::size_t j = 0; j < map.sequence(t).size(); ++j) {
        const Position p = map.sequence(t).position(j);
        if (p.known()) nearest = std::min(nearest, std::hypot(p.x - query[q].x, p.y - query[q].y));
      }
    if (nearest > radius) return !r.matched;
    if (!r.matched) return false;
    const Position p = map.sequence(r.match.sequence).position(r.match.frame);
    return p.known() && std::hypot(p.x - query[q].x, p.y - query[q].y) <= radius;
  }
};

// One picture row per query: the costs of sequence 0's frames (columns sampled down to at
// most kPictureCols), dark = alike, each row stretched to its own range.
constexpr std::size_t kPictureCols = 1000;
std::vector<unsigned char> cost_row(const QueryCosts& costs, std::uint32_t length) {
  const std::size_t w = std::min<std::size_t>(length, kPictureCols);
  std::vector<float> v(w);
  for (std::size_t x = 0; x < w; ++x)
    v[x] = costs.cost(0, static_cast<std::uint32_t>(x * length / w));
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  std::vector<unsigned char> out(w);
  for (std::size_t x = 0; x < w; ++x)
    out[x] = static_cast<unsigned char>(*hi > *lo ? 255.0 * (v[x] - *lo) / (*hi - *lo) : 255.0);
  return out;
}

void draw_picture(const std::string& path, std::size_t rows, std::size_t cols,
                  const std::vector<std::vector<unsigned char>>& cost_rows,
                  const std::vector<std::vector<FrameRef>>& explored,
                  const std::vector<PathEntry>& final_path) {
  const int w = static_cast<int>(std::min<std::size_t>(cols, kPictureCols));
  const int h = static_cast<int>(std::min<std::size_t>(rows, 2000));
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  for (std::size_t q = 0; q < cost_rows.size(); ++q) {
    const int y = static_cast<int>(q * static_cast<std::size_t>(h) / rows);
    for (int x = 0; x < w && x < static_cast<int>(cost_rows[q].size()); ++x) {
      const unsigned char g = static_cast<unsigned char>(128 + cost_rows[q][x] / 2);
      img.at<cv::Vec3b>(y, x) = {g, g, g};
    }
  }
  auto put = [&](std::size_t q, std::size_t j, cv::Vec3b c) {
    const int y = static_cast<int>(q * static_cast<std::size_t>(h) / rows);
    const int x = static_cast<int>(j * static_cast<std::size_t>(w) / cols);
    if (y < h && x < w) img.at<cv::Vec3b>(y, x) = c;
  };
  // Sequence 0's columns only: other sequences have frame numbers of their own.
  for (std::size_t q = 0; q < explored.size(); ++q)
    for (const FrameRef& f : explored[q])
      if (f.sequence == 0) put(q, f.frame, {230, 190, 60});
  for (const PathEntry& e : final_path)
    if (e.match.sequence == 0)
      put(e.query, e.match.frame, e.real ? cv::Vec3b(0, 0, 220) : cv::Vec3b(220, 120, 0));
  // Small matrices are scaled up so that a person can see the cells.
  const int scale = std::max(1, 600 / std::max(w, h));
  if (scale > 1) cv::resize(img, img, cv::Size(w * scale, h * scale), 0, 0, cv::INTER_NEAREST);
  if (!cv::imwrite(path, img)) throw make_error(path, "cannot write picture");
}

void run_localize(const LocalizeArgs& a) {
  const LocalizerConfig cfg = load_localizer_config(a.config);
  std::unique_ptr<Map> map;
  std::unique_ptr<Localizer> loc;
  std::unique_ptr<QueryStream> stream;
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
    stream = open_query_stream(a.query, std::cin, a.every);
    std::printf("localizing %s against %s (%zu sequences, %zu frames)\n", a.query.c_str(),
                a.map.c_str(), map->sequence_count(), map->frame_count());
  }
  Truth truth{{}, a.truth_radius};
  if (!a.truth.empty()) {
    if (!map) throw Error("--truth-poses needs a map with positions");
    const PoseTable table = read_pose_table(a.truth);
    for (const PoseRow& r : table.rows) {
      const std::size_t idx = table.has_frame ? r.frame : truth.query.size();
      if (truth.query.size() <= idx) truth.query.resize(idx + 1);
      truth.query[idx] = r.value;
    }
  }
  ResultsWriter out(a.out, names);
  const std::string final_file = a.final_path.empty() ? default_final(a.out) : a.final_path;
  std::vector<PathEntry> final_path;
  std::vector<std::vector<FrameRef>> explored;
  std::vector<std::vector<unsigned char>> cost_rows;
  if (!a.picture.empty()) loc->record_explored(true);
  std::vector<double> micros;
  std::size_t matched = 0, correct = 0, relocalizations = 0, evaluations = 0;
  auto account = [&](const LocalizeResult& r, double us) {
    out.write(r);
    micros.push_back(us);
    matched += r.matched;
    relocalizations += r.relocalized;
    evaluations += r.evaluations;
    if (!a.truth.empty()) correct += truth.correct(*map, r.query, r);
    if (!a.picture.empty()) {
      explored.push_back(loc->last_explored());
      if (cost_rows.size() < 2000)
        cost_rows.push_back(cost_row(loc->last_costs(), loc->layout().sequence_length(0)));
    }
    for (auto& e : loc->take_final_path()) final_path.push_back(e);
  };
  if (stream) {
    QueryFrame f;
    while (stream->next(f)) {
      const auto t0 = std::chrono::steady_clock::now();
      const LocalizeResult r =
          f.descriptors ? loc->localize(*f.descriptors, f.row) : loc->localize(f.image);
      account(
          r,
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
  } else {
    for (std::size_t q = 0; q < loc->matrix_rows(); ++q) {
      const auto t0 = std::chrono::steady_clock::now();
      const LocalizeResult r = loc->localize_next_row();
      account(
          r,
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  out.close();
  for (auto& e : loc->finish()) final_path.push_back(e);
  {
    ResultsWriter fin(final_file, names);
    for (const auto& e : final_path) fin.write(e);
    fin.close();
  }
  const std::size_t n = micros.size();
  if (n == 0) throw Error("the query stream had no frames");
  std::printf("%zu queries: %zu matched, %zu hidden, %zu relocalizations\n", n, matched,
              n - matched, relocalizations);
  if (loc->index_unavailable() > 0)
    std::printf("%zu queries found the candidate index unavailable (answered without candidates)\n",
                loc->index_unavailable());
  std::printf(
      "time per query (describe + search, image decoding excluded): median %.1f us, p95 %.1f us, "
      "p99 %.1f us; "
      "%.1f cost evaluations a query\n",
      percentile(micros, 0.5), percentile(micros, 0.95), percentile(micros, 0.99),
      static_cast<double>(evaluations) / static_cast<double>(n));
  if (!a.truth.empty())
    std::printf(
        "accuracy online (a match within %.0f m, or no match where the map has no frame "
        "that near): %.4f\n",
        a.truth_radius, static_cast<double>(correct) / static_cast<double>(n));
  std::printf("wrote %s (online answers) and %s (final path)\n", a.out.c_str(), final_file.c_str());
  if (!a.picture.empty()) {
    const std::size_t cols = loc->layout().sequence_length(0);
    draw_picture(a.picture, n, cols, cost_rows, explored, final_path);
    std::printf(
        "wrote %s: sequence 0's cost matrix (dark = alike), explored nodes blue, "
        "final path red (orange = hidden)\n",
        a.picture.c_str());
  }
}

const RegisterCommand localize_command("localize", 40, [](CLI::App& app) {
  auto a = std::make_shared<LocalizeArgs>();
  auto* cmd = app.add_subcommand("localize", "Localize a query stream against a map, online");
  cmd->add_option("--map", a->map, "Map directory (seqloc build-map)");
  cmd->add_option("--query", a->query,
                  "Image folder, image list, video file, - (paths on stdin), camera:N, or .npy");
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
  cmd->add_option("--every", a->every, "Keep every k-th frame of a video or camera")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-verify", a->no_verify, "Skip the map's full checksums (sizes still checked)");
  cmd->callback([a] { run_localize(*a); });
});

}  // namespace
}  // namespace seqloc::app
