// `seqloc eval`: every method of the harness (graph, exact, fi, ablem, seqslam) on one map
// and one query drive with ground truth; writes report.json, metrics.csv, curves.csv,
// answers.csv, PNG plots and summary.md to --out; with the graph / exact searches also
// robustness.csv: one row per query stream (the drive as it is, and streams derived from it
// by --speeds and --detour, eval/eval_robust.hpp). With --matrix instead of --map /
// --query, graph and exact run on a precomputed cost or similarity matrix.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/command_registry.hpp"
#include "apps/drive_inputs.hpp"
#include "engine/localizer_config.hpp"
#include "engine/query_stream.hpp"
#include "eval/calibrate.hpp"
#include "eval/eval_baselines.hpp"
#include "eval/eval_fabmap.hpp"
#include "eval/eval_methods.hpp"
#include "eval/eval_report.hpp"
#include "eval/eval_robust.hpp"
#include "eval/eval_truth.hpp"
#include "features/describer.hpp"
#include "graph/cost_sources.hpp"
#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"
#include "io/npy.hpp"
#include "maps/map_io.hpp"

namespace seqloc::app {
namespace {

struct EvalArgs {
  std::string map, query, methods, out, config;
  std::string speeds, detour, detour_images, matrix, matrix_kind = "cost";
  TruthSpec truth;
  bool no_verify = false, seqslam_online = false, no_sweep = false;
  RecordedDriveOptions recorded;  // a bag query (drive.bag:/topic)
  std::size_t ablem_length = 300, sweep_points = 15, matrix_side = 900;
  bool matrix_jpeg = false, list_methods = false;
  std::string fabmap_model, fabmap_config, fabmap_colour_model, fabmap_colour_config;
  std::string fabmap_group = "5:2";
  int seqslam_ds = 10;
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, sep))
    if (!x.empty()) out.push_back(x);
  return out;
}

std::string machine() {
  std::ifstream in("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " threads";
}

// ---- pictures --------------------------------------------------------------------------
const std::map<std::string, cv::Scalar> kColours = {
    {"graph", {40, 40, 220}}, {"exact", {200, 60, 200}}, {"fi", {200, 120, 30}},
    {"ablem", {30, 150, 240}}, {"seqslam", {150, 150, 20}}, {"fabmap", {60, 160, 60}},
    {"fabmap-group", {20, 110, 20}}, {"fabmap-colour", {140, 90, 40}},
    {"fabmap-colour-group", {100, 60, 20}}, {"graph-fabmap", {90, 20, 140}}};
cv::Scalar colour(const std::string& m) {
  const auto it = kColours.find(m);
  return it == kColours.end() ? cv::Scalar(90, 90, 90) : it->second;
}
void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45,
          cv::Scalar c = {0, 0, 0}) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}
std::string fmt(double v, int d = 2) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", d, v);
  return b;
}
void write_png(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw make_error(path, "cannot write picture");
}

// Axes of a plot box: x0..x1 maps to left..right, y 0..1 to bottom..top.
struct Box {
  cv::Rect r;
  double x0, x1;
  cv::Point at(double x, double y) const {
    const double fx = x1 > x0 ? (x - x0) / (x1 - x0) : 0.5;
    return {r.x + static_cast<int>(std::lround(fx * r.width)),
            r.y + r.height - static_cast<int>(std::lround(y * r.height))};
  }
  void draw(cv::Mat& img, const std::string& xlabel, const std::string& ylabel, int xticks) const {
    cv::rectangle(img, r, {0, 0, 0}, 1);
    for (int i = 0; i <= 5; ++i) {
      const double y = i / 5.0;
      const cv::Point p = at(x0, y);
      cv::line(img, p, p + cv::Point(-4, 0), {0, 0, 0});
      cv::line(img, p, at(x1, y), {225, 225, 225});
      text(img, fmt(y, 1), p + cv::Point(-30, 4), 0.4);
    }
    for (int i = 0; i <= xticks; ++i) {
      const double x = x0 + (x1 - x0) * i / xticks;
      const cv::Point p = at(x, 0);
      cv::line(img, p, p + cv::Point(0, 4), {0, 0, 0});
      text(img, fmt(x, std::fabs(x1 - x0) < 20 ? 2 : 0), p + cv::Point(-14, 18), 0.4);
    }
    text(img, xlabel, {r.x + r.width / 2 - 30, r.y + r.height + 36}, 0.5);
    text(img, ylabel, {r.x - 45, r.y - 10}, 0.5);
  }
};

void plot_pr(const std::string& path, const std::vector<MethodReport>& reports) {
  cv::Mat img(560, 760, CV_8UC3, cv::Scalar(255, 255, 255));
  const Box box{{70, 40, 460, 460}, 0, 1};
  box.draw(img, "recall", "precision", 5);
  text(img, "precision-recall, best match per query", {160, 25}, 0.55);
  int row = static_cast<int>(reports.size());
  for (std::size_t k = reports.size(); k-- > 0;) {  // the first method drawn last, on top
    const MethodReport& r = reports[k];
    --row;
    std::vector<cv::Point> pts;
    if (!r.pr.points.empty()) pts.push_back(box.at(0, r.pr.points.front().precision));
    for (const auto& p : r.pr.points) pts.push_back(box.at(p.recall, p.precision));
    cv::polylines(img, pts, false, colour(r.name), 2, cv::LINE_AA);
    const cv::Point l(550, 60 + 24 * row);
    cv::line(img, l, l + cv::Point(24, 0), colour(r.name), 3);
    text(img, r.name + "  AUC " + fmt(r.pr.auc, 3), l + cv::Point(30, 5));
  }
  write_png(path, img);
}

void plot_accuracy(const std::string& path, const std::vector<MethodReport>& reports) {
  const int cols = std::min<int>(3, static_cast<int>(reports.size()));
  const int rows = (static_cast<int>(reports.size()) + cols - 1) / cols;
  cv::Mat img(rows * 300 + 30, cols * 330 + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  text(img, "accuracy (paper 001, 0.5 rule) against the non-match cost m", {20, 20}, 0.55);
  for (std::size_t k = 0; k < reports.size(); ++k) {
    const MethodReport& r = reports[k];
    if (r.accuracy.points.empty()) continue;
    double lo = r.accuracy.points.front().m, hi = lo;
    for (const auto& p : r.accuracy.points) lo = std::min(lo, p.m), hi = std::max(hi, p.m);
    const int cx = 60 + static_cast<int>(k % cols) * 330, cy = 60 + static_cast<int>(k / cols) * 300;
    const Box box{{cx, cy, 250, 190}, lo, hi};
    box.draw(img, "m (" + r.name + " score)", "acc", 4);
    std::vector<std::pair<double, double>> v;
    for (const auto& p : r.accuracy.points) v.push_back({p.m, p.counts.accuracy()});
    std::sort(v.begin(), v.end());
    std::vector<cv::Point> pts;
    for (const auto& [m, a] : v) pts.push_back(box.at(m, a));
    cv::polylines(img, pts, false, colour(r.name), 2, cv::LINE_AA);
    const auto& b = r.accuracy.points[r.accuracy.best];
    cv::circle(img, box.at(b.m, b.counts.accuracy()), 5, {0, 0, 0}, 2, cv::LINE_AA);
    text(img, r.name + ": best " + fmt(b.counts.accuracy(), 3) + " at m = " + fmt(b.m, 2),
         {cx, cy - 8}, 0.45, colour(r.name));
  }
  write_png(path, img);
}

// The cost matrix of the ground truth's first sequence (n frames; `row_of(q, out)` fills
// query q's costs), rows = queries, grey (dark = alike, each row stretched to its range),
// the truth in green and each method's answers.
void plot_matrix(const std::string& path, std::size_t n, std::size_t nq,
                 const std::function<void(std::size_t, float*)>& row_of, const GroundTruth& gt,
                 const std::vector<MethodRun>& runs, std::size_t side) {
  const std::uint32_t seq = 0;
  const int w = static_cast<int>(std::min<std::size_t>(n, side));
  const int h = static_cast<int>(std::min<std::size_t>(nq, side));
  cv::Mat img(h + 40, w + 20, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<float> row(n);
  for (int y = 0; y < h; ++y) {
    const std::size_t q = static_cast<std::size_t>(y) * nq / static_cast<std::size_t>(h);
    row_of(q, row.data());
    const auto [lo, hi] = std::minmax_element(row.begin(), row.end());
    for (int x = 0; x < w; ++x) {
      const float v = row[static_cast<std::size_t>(x) * n / static_cast<std::size_t>(w)];
      const auto g = static_cast<unsigned char>(*hi > *lo ? 110 + 145.0 * (v - *lo) / (*hi - *lo) : 255);
      img.at<cv::Vec3b>(y + 10, x + 10) = {g, g, g};
    }
  }
  auto put = [&](std::size_t q, std::uint32_t f, cv::Scalar c, int r) {
    const int y = static_cast<int>(q * static_cast<std::size_t>(h) / nq) + 10;
    const int x = static_cast<int>(f * static_cast<std::size_t>(w) / n) + 10;
    cv::circle(img, {x, y}, r, c, -1);
  };
  // The truth as single light-green pixels; answers on top (wrong ones larger, so errors
  // stand out), the graph search drawn last.
  for (std::size_t q = 0; q < gt.queries() && q < nq; ++q)
    for (const FrameRef& f : gt.matches[q])
      if (f.sequence == seq) put(q, f.frame, {120, 230, 120}, 0);
  for (std::size_t k = runs.size(); k-- > 0;) {
    const MethodRun& run = runs[k];
    const auto& ans = run.decides ? run.decided : run.best;
    for (std::size_t q = 0; q < ans.size(); ++q)
      if (ans[q].present && ans[q].match.sequence == seq)
        put(q, ans[q].match.frame, colour(run.name), gt.correct(q, ans[q].match) ? 1 : 2);
  }
  int x = 10;
  text(img, "truth", {x + 10, h + 32});
  cv::circle(img, {x + 4, h + 28}, 4, {60, 200, 60}, -1);
  x += 70;
  for (const MethodRun& run : runs) {
    cv::circle(img, {x + 4, h + 28}, 4, colour(run.name), -1);
    text(img, run.name, {x + 10, h + 32});
    x += 80;
  }
  write_png(path, img);
}

void write_text(const std::string& path, const std::string& text) { write_file_atomically(path, text); }

// FAB-MAP's inputs for one model (eval/eval_methods.hpp's FabMapWords), computed once and
// shared by the methods of that model.
using FabMapInputs = FabMapWords;
FabMapInputs& fabmap_inputs(const std::string& model_path, const std::string& config_path,
                            const Map& map, const EvalArgs& a, std::size_t queries,
                            const std::vector<std::string>& query_names,
                            std::unique_ptr<FabMapInputs>& slot) {
  if (slot) return *slot;
  if (query_names.empty())
    throw make_error("--query", "FAB-MAP needs the query drive as images, not descriptors");
  auto f = std::make_unique<FabMapInputs>();
  f->config = fabmap::load_fabmap_config(config_path);
  f->model = fabmap::FabMapModel::load(model_path, &f->config);
  std::printf("fabmap: words of %zu map and %zu query frames (%s) ...\n", map.frame_count(),
              queries, model_path.c_str());
  f->map_words = fabmap_map_words(f->model, map);
  // The query frames through the frame source the descriptors were read from (folder, list,
  // video, bag topic with the same --every / --min-distance).
  std::istringstream no_input;
  const auto stream = open_query_stream(a.query, no_input, a.recorded.every, a.recorded);
  std::vector<std::string> names;
  f->query_words = fabmap_stream_words(f->model, *stream, a.query, {}, &names);
  if (names != query_names)
    throw make_error(a.query, "FAB-MAP read " + std::to_string(names.size()) +
                                  " query frames, the other methods " +
                                  std::to_string(query_names.size()) +
                                  " (did the drive change meanwhile?)");
  slot = std::move(f);
  return *slot;
}

// "N:T": N frames per place, a word present when seen at least T times.
fabmap::Grouping parse_group(const std::string& s) {
  fabmap::Grouping g;
  char* end = nullptr;
  const long n = std::strtol(s.c_str(), &end, 10);
  long t = -1;
  if (*end == ':') t = std::strtol(end + 1, &end, 10);
  if (*end != '\0' || n < 1 || t < 1 || t > n)
    throw make_error("--fabmap-group", "'" + s + "' is not N:T with 1 <= T <= N (e.g. 5:2)");
  g.size = static_cast<std::size_t>(n);
  g.min_count = static_cast<std::uint32_t>(t);
  return g;
}

// The derived streams the options ask for (none without --speeds / --detour); `queries` is
// the drive's length, `detour_frames` the detour source's (0 when none is given).
std::vector<DerivedStream> derived_streams(const EvalArgs& a, std::size_t queries,
                                           std::size_t detour_frames) {
  std::vector<DerivedStream> out;
  if (!a.speeds.empty())
    for (double s : parse_speeds(a.speeds)) out.push_back(speed_stream(queries, s));
  if (!a.detour.empty()) {
    if (a.detour_images.empty())
      throw make_error("--detour", "needs --detour-images (the frames the map does not hold)");
    for (const DetourSpec& d : parse_detours(a.detour))
      out.push_back(detour_stream(queries, d, detour_frames));
  } else if (!a.detour_images.empty()) {
    throw make_error("--detour-images", "given without --detour A:B");
  }
  return out;
}

bool is_search(const std::string& m) { return eval_method(m, "--methods").search.has_value(); }

// The harness's options of the registry's methods.
MethodOptions method_options(const EvalArgs& a, bool fabmap = true) {
  MethodOptions o;
  o.sweep = !a.no_sweep;
  o.sweep_points = a.sweep_points;
  o.ablem_length = a.ablem_length;
  o.seqslam_ds = a.seqslam_ds;
  o.seqslam_online = a.seqslam_online;
  if (fabmap) o.fabmap_group = parse_group(a.fabmap_group);
  return o;
}

// The sequence detector's table of a stream's raw-cost rows (the return reference);
// nullptr = the drive itself. An empty function: the reference is not measured.
using DetectorTableOf = std::function<SequenceDetectorTable(const DerivedStream*)>;

// Windows of the return reference's sequence detector: 1 .. 16 queries (on Nordland's LDB
// costs the best window at a few percent of false alarms is 5-8).
constexpr std::size_t kDetectorWindows = 16;

bool has_return(const GroundTruth& t) {
  for (std::size_t q = 1; q < t.queries(); ++q)
    if (t.has_match(q) && !t.has_match(q - 1)) return true;
  return false;
}

// The return reference of a stream's rows [first, rows.size()), each at its own off-map
// false alarms, when the stream has a return and the table can be made.
void set_references(std::vector<RobustnessRow>& rows, std::size_t first, const GroundTruth& t,
                    const DerivedStream* s, const DetectorTableOf& table_of) {
  if (!table_of || first == rows.size() || !has_return(t)) return;
  const SequenceDetectorTable table = table_of(s);
  for (std::size_t i = first; i < rows.size(); ++i) {
    const double fa =
        std::isfinite(rows[i].off_map_no_match) ? 1.0 - rows[i].off_map_no_match : 0.0;
    rows[i].reference = detector_reference(table, t, fa);
  }
}

// Robustness rows of the drive itself ("plain", from the runs already made, for every method
// that decides: graph, exact, graph-fabmap) and of each derived stream (graph and exact
// re-run at the configured m: `run(method, stream)`), with the return reference where a
// stream returns to the map (`table_of`).
std::vector<RobustnessRow> robustness_rows(
    const std::vector<MethodRun>& runs, const GroundTruth& gt, const LocalizerConfig& cfg,
    const std::vector<DerivedStream>& streams,
    const std::function<MethodRun(const std::string&, const DerivedStream&)>& run,
    const DetectorTableOf& table_of) {
  std::vector<RobustnessRow> rows;
  const double m = cfg.search.non_match_cost;
  std::vector<std::string> searches;
  for (const MethodRun& r : runs) {
    if (r.decides) rows.push_back(robustness_row("plain", gt, r, m));  // graph-fabmap too
    if (eval_method(r.name).search) searches.push_back(r.name);
  }
  set_references(rows, 0, gt, nullptr, table_of);
  for (const DerivedStream& s : streams) {
    const GroundTruth t = derive_truth(gt, s);
    const std::size_t first = rows.size();
    for (const std::string& name : searches) {
      const auto t0 = std::chrono::steady_clock::now();
      rows.push_back(robustness_row(s.name, t, run(name, s), m, &s));
      const RobustnessRow& r = rows.back();
      const std::string detour =
          std::isfinite(r.detour_no_match) ? "  (the detour's own " + fmt(r.detour_no_match, 4) + ")"
                                           : "";
      std::printf("%-16s %-6s accuracy %.4f  on-map right %s  off-map no match %s%s  (%.1f s)\n",
                  s.name.c_str(), name.c_str(), r.accuracy,
                  std::isfinite(r.on_map_right) ? fmt(r.on_map_right, 4).c_str() : "-",
                  std::isfinite(r.off_map_no_match) ? fmt(r.off_map_no_match, 4).c_str() : "-",
                  detour.c_str(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    set_references(rows, first, t, &s, table_of);
    for (std::size_t i = first; i < rows.size(); ++i)
      if (!std::isnan(rows[i].reference.recover_mean))
        std::printf(
            "%-16s %-6s queries to recover %s; the sequence detector at its false alarms "
            "(%.4f): %.1f (window %zu)\n",
            s.name.c_str(), rows[i].method.c_str(),
            std::isfinite(rows[i].recovery.mean) ? fmt(rows[i].recovery.mean, 1).c_str() : "-",
            rows[i].reference.false_alarms, rows[i].reference.recover_mean,
            rows[i].reference.window);
  }
  return rows;
}

// The files every evaluation writes. `sequence_name(s)` names a map sequence in answers.csv;
// `row_of` and `frames` draw the cost matrix of the first sequence.
void write_outputs(const EvalArgs& a, const EvalContext& ctx, const GroundTruth& gt,
                   const std::vector<MethodRun>& runs, const std::vector<MethodReport>& reports,
                   const std::function<std::string(std::uint32_t)>& sequence_name,
                   std::size_t frames, const std::function<void(std::size_t, float*)>& row_of) {
  const std::string dir = a.out + "/";
  write_text(dir + "report.json", report_json(ctx, reports));
  write_text(dir + "metrics.csv", report_metrics_csv(reports));
  write_text(dir + "curves.csv", report_curves_csv(reports));
  if (!ctx.robustness.empty()) write_text(dir + "robustness.csv", robustness_csv(ctx.robustness));
  std::ostringstream ans;
  ans << "method,query,present,sequence,frame,score,decided,correct,confidence\n";
  for (const MethodRun& r : runs)
    for (std::size_t q = 0; q < r.best.size(); ++q) {
      const Answer& b = r.best[q];
      const bool decided = r.decides ? r.decided[q].present : b.present;
      ans << r.name << "," << q << "," << b.present << ",";
      if (b.present)
        ans << sequence_name(b.match.sequence) << "," << b.match.frame << "," << b.score;
      else
        ans << ",,";
      ans << "," << decided << "," << (b.present && gt.correct(q, b.match)) << ",";
      if (q < r.confidence.size()) ans << r.confidence[q];
      ans << "\n";
    }
  write_text(dir + "answers.csv", ans.str());
  plot_pr(dir + "pr.png", reports);
  plot_accuracy(dir + "accuracy.png", reports);
  const std::string matrix = a.matrix_jpeg ? "matrix.jpg" : "matrix.png";
  plot_matrix(dir + matrix, frames, ctx.queries, row_of, gt, runs, a.matrix_side);
  write_text(dir + "summary.md", report_markdown(ctx, reports, {"pr.png", "accuracy.png", matrix}));
  if (ctx.has_lazy_vs_exact)
    std::printf(
        "lazy vs exact: %.1f%% same answers, %.1f%% of its best accuracy, %.2f%% of its cost "
        "evaluations\n",
        100 * ctx.lazy_vs_exact.agreement, 100 * ctx.lazy_vs_exact.accuracy_ratio,
        100 * ctx.lazy_vs_exact.evaluation_fraction);
  std::printf(
      "wrote "
      "%s{summary.md,report.json,metrics.csv,curves.csv,answers.csv,%spr.png,accuracy.png,%s}\n",
      dir.c_str(), ctx.robustness.empty() ? "" : "robustness.csv,", matrix.c_str());
}

void print_report(const MethodReport& r, double seconds) {
  std::printf("%-8s best accuracy %.4f  PR AUC %.4f  R@1 %.4f  (%.1f s)\n", r.name.c_str(),
              r.accuracy.best_accuracy(), r.pr.auc, r.recall_drop[0], seconds);
}

void set_lazy_vs_exact(EvalContext& ctx, const std::vector<MethodRun>& runs,
                       const std::vector<MethodReport>& reports) {
  const MethodRun* lazy = nullptr;
  const MethodRun* exact = nullptr;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].name == "graph") lazy = &runs[i];
    if (runs[i].name == "exact") exact = &runs[i];
  }
  if (!lazy || !exact) return;
  const auto& lr = reports[static_cast<std::size_t>(lazy - runs.data())];
  const auto& er = reports[static_cast<std::size_t>(exact - runs.data())];
  ctx.has_lazy_vs_exact = true;
  ctx.lazy_vs_exact = compare_lazy_exact(*lazy, *exact, lr, er);
}

// The ground truth of a matrix's rows: align:T or a matching-set CSV over its columns.
GroundTruth matrix_truth(const TruthSpec& t, std::size_t rows, std::size_t cols) {
  if (t.places || !t.sequence.empty())
    throw make_error("--matrix", "--gt-places and --gt-sequence need a map, not a matrix");
  const auto len = static_cast<std::uint32_t>(cols);
  if (t.source == "align" || t.source.rfind("align:", 0) == 0) {
    long tol = 1;
    if (t.source.size() > 6) {
      char* end = nullptr;
      tol = std::strtol(t.source.c_str() + 6, &end, 10);
      if (*end != '\0' || tol < 0) throw make_error("--gt", "align:T needs a frame count T >= 0");
    }
    return truth_by_alignment(rows, 0, len, static_cast<std::uint32_t>(tol));
  }
  std::ifstream in(t.source);
  if (!in) throw make_error(t.source, "cannot open ground truth (or give align:T)");
  std::string header;
  std::getline(in, header);
  if (header.rfind("query_index,matching_ref_indices", 0) != 0)
    throw make_error(t.source,
                     "with --matrix the ground truth is align:T or a matching-set CSV "
                     "(header query_index,matching_ref_indices)");
  return truth_from_csv(t.source, 0, len, rows);
}

// `seqloc eval --matrix`: graph and exact on a precomputed matrix (rows = queries).
void run_eval_matrix(const EvalArgs& a) {
  if (!a.map.empty() || !a.query.empty())
    throw make_error("--matrix", "replaces --map and --query; give one or the other");
  if (a.matrix_kind != "cost" && a.matrix_kind != "similarity")
    throw make_error("--matrix-values", "'" + a.matrix_kind + "' is neither cost nor similarity");
  const auto can_run_on_matrix = [](const EvalMethod& m) { return static_cast<bool>(m.run_matrix); };
  std::vector<std::string> methods = split(a.methods, ',');
  if (methods.empty())  // every method that runs on a matrix (graph, exact)
    for (const EvalMethod& m : eval_methods())
      if (m.run_matrix) methods.push_back(m.name);
  for (const auto& m : methods)
    if (!eval_method(m, "--methods").run_matrix)
      throw make_error("--methods", "'" + m + "' cannot run on a matrix (" +
                                        eval_method_names(can_run_on_matrix) + " can)");
  LocalizerConfig cfg;
  if (!a.config.empty()) cfg = load_localizer_config(a.config);
  const auto kind =
      a.matrix_kind == "similarity" ? MatrixCosts::Values::Similarity : MatrixCosts::Values::Cost;
  std::printf("reading %s ...\n", a.matrix.c_str());
  const MatrixCosts mat = MatrixCosts::load(a.matrix, kind);
  const GroundTruth gt = matrix_truth(a.truth, mat.rows(), mat.cols());
  std::unique_ptr<MatrixCosts> detour;
  if (!a.detour_images.empty()) {
    detour = std::make_unique<MatrixCosts>(MatrixCosts::load(a.detour_images, kind));
    if (detour->cols() != mat.cols())
      throw make_error(a.detour_images, "has " + std::to_string(detour->cols()) +
                                            " columns, --matrix " + std::to_string(mat.cols()));
  }
  const auto streams = derived_streams(a, mat.rows(), detour ? detour->rows() : 0);
  std::filesystem::create_directories(a.out);
  std::printf("%zu queries (%zu with a match) against %zu frames; ground truth: %s\n", mat.rows(),
              gt.queries_with_match(), mat.cols(), gt.rule.c_str());
  const MethodOptions options = method_options(a, false);  // graph, exact: no FAB-MAP
  std::vector<MethodRun> runs;
  std::vector<MethodReport> reports;
  runs.reserve(methods.size());
  for (const auto& m : methods) {
    const auto t0 = std::chrono::steady_clock::now();
    MethodResult r = run_eval_method_on_matrix(eval_method(m), mat, cfg, gt, options);
    runs.push_back(std::move(r.run));
    reports.push_back(std::move(r.report));
    print_report(reports.back(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  EvalContext ctx;
  ctx.map = a.matrix;
  ctx.query = a.matrix;
  ctx.truth_rule = gt.rule;
  ctx.descriptor = "precomputed matrix of " + a.matrix_kind +
                   (a.matrix_kind == "similarity" ? "s (cost = 1 - s)" : "s");
  ctx.config = a.config.empty() ? "built-in defaults" : a.config;
  ctx.machine = machine();
  ctx.map_sequences = 1;
  ctx.map_frames = mat.cols();
  ctx.queries = mat.rows();
  ctx.queries_with_truth = gt.queries_with_match();
  set_lazy_vs_exact(ctx, runs, reports);
  ctx.robustness = robustness_rows(
      runs, gt, cfg, streams,
      [&](const std::string& m, const DerivedStream& s) {
        return eval_method(m).run_matrix(derive_matrix(mat, detour.get(), s), cfg);
      },
      [&](const DerivedStream* s) {
        std::unique_ptr<MatrixCosts> derived;
        if (s) derived = std::make_unique<MatrixCosts>(derive_matrix(mat, detour.get(), *s));
        const MatrixCosts& rows = s ? *derived : mat;
        return sequence_detector_table(
            rows.rows(), rows.cols(),
            [&](std::size_t q, float* out) {
              std::copy(rows.row_values(q), rows.row_values(q) + rows.cols(), out);
            },
            kDetectorWindows, static_cast<std::size_t>(cfg.search.distinct_radius));
      });
  write_outputs(
      a, ctx, gt, runs, reports, [](std::uint32_t) { return std::string("matrix"); }, mat.cols(),
      [&](std::size_t q, float* out) {
        std::copy(mat.row_values(q), mat.row_values(q) + mat.cols(), out);
      });
}

void run_eval(const EvalArgs& a) {
  if (a.list_methods) {
    std::fputs(eval_methods_table().c_str(), stdout);
    return;
  }
  if (a.out.empty()) throw make_error("--out", "is required (the output folder)");
  if (!a.matrix.empty()) return run_eval_matrix(a);
  if (a.map.empty() || a.query.empty())
    throw make_error("eval", "give --map and --query (or --matrix)");
  std::vector<std::string> methods = split(a.methods, ',');
  if (methods.empty()) methods = default_eval_methods();  // graph, exact, fi, ablem, seqslam
  for (const auto& m : methods) eval_method(m, "--methods");  // unknown: the registered ones
  for (const auto& m : methods) {
    const EvalMethod& method = eval_method(m);
    if (method.has_need(kNeedsFabMapModel) && (a.fabmap_model.empty() || a.fabmap_config.empty()))
      throw make_error("--methods", m + " needs --fabmap-model and --fabmap-config (seqloc fabmap train)");
    if (method.has_need(kNeedsColourFabMapModel) &&
        (a.fabmap_colour_model.empty() || a.fabmap_colour_config.empty()))
      throw make_error("--methods", m + " needs --fabmap-colour-model and --fabmap-colour-config");
  }
  const MethodOptions options = method_options(a);
  // Bad robustness options fail before the long work.
  if (!a.speeds.empty()) parse_speeds(a.speeds);
  if (!a.detour.empty()) parse_detours(a.detour);
  if (!a.detour_images.empty() && a.detour.empty())
    throw make_error("--detour-images", "given without --detour A:B");
  if ((!a.speeds.empty() || !a.detour.empty()) &&
      std::none_of(methods.begin(), methods.end(), is_search))
    throw make_error(a.speeds.empty() ? "--detour" : "--speeds",
                     "derived streams run graph and exact: give one of them in --methods");
  const DriveInputs in = load_drive_inputs(a.config, a.map, a.query, !a.no_verify, a.recorded);
  const LocalizerConfig& cfg = in.config;
  const Map& map = in.map;
  const DescriptorMatrix& queries = in.queries;
  const GroundTruth gt = load_ground_truth(a.truth, map, queries.rows(), in.query_images);
  DescriptorMatrix detour;
  if (!a.detour_images.empty()) {
    std::printf("reading %s ...\n", a.detour_images.c_str());
    detour = read_query_drive(a.detour_images, cfg.descriptor);
  }
  const auto streams = derived_streams(a, queries.rows(), detour.rows());
  std::filesystem::create_directories(a.out);
  std::printf("%zu queries (%zu with a match) against %zu frames; ground truth: %s\n",
              queries.rows(), gt.queries_with_match(), map.frame_count(), gt.rule.c_str());

  std::unique_ptr<FabMapInputs> fab_plain, fab_colour;  // loaded when a fabmap method runs
  MethodInputs inputs;
  inputs.map = &map;
  inputs.queries = &queries;
  inputs.config = &cfg;
  inputs.truth = &gt;
  inputs.options = options;
  inputs.fabmap = [&](FabMapStack stack) -> const FabMapWords& {
    const bool colour = stack == FabMapStack::Colour;
    return fabmap_inputs(colour ? a.fabmap_colour_model : a.fabmap_model,
                         colour ? a.fabmap_colour_config : a.fabmap_config, map, a, queries.rows(),
                         in.query_images, colour ? fab_colour : fab_plain);
  };
  std::vector<MethodRun> runs;
  std::vector<MethodReport> reports;
  runs.reserve(methods.size());
  for (const auto& m : methods) {
    const auto t0 = std::chrono::steady_clock::now();
    MethodResult r = run_eval_method(eval_method(m), inputs);
    runs.push_back(std::move(r.run));
    reports.push_back(std::move(r.report));
    print_report(reports.back(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  EvalContext ctx;
  ctx.map = a.map;
  ctx.query = a.query;
  ctx.truth_rule = gt.rule;
  const DescriptorSpec& spec = map.descriptor_spec();
  ctx.descriptor = spec.method + " " + to_string(spec.kind) + " x" + std::to_string(spec.dims) +
                   (spec.ldb_selection.empty() ? "" : " (" + spec.ldb_selection + ")");
  ctx.config = a.config.empty() ? "built-in defaults" : a.config;
  ctx.machine = machine();
  ctx.map_sequences = map.sequence_count();
  ctx.map_frames = map.frame_count();
  ctx.queries = queries.rows();
  ctx.queries_with_truth = gt.queries_with_match();
  set_lazy_vs_exact(ctx, runs, reports);
  DescriptorCosts costs({&map.sequence(0).descriptors()}, cfg.float_metric);
  const auto n0 = static_cast<std::uint32_t>(map.sequence(0).size());
  // The return reference needs one sequence: its detector follows a single drive's frames.
  DetectorTableOf table_of;
  if (map.sequence_count() == 1)
    table_of = [&](const DerivedStream* s) {
      DescriptorMatrix derived;
      if (s) derived = derive_queries(queries, detour.empty() ? nullptr : &detour, *s);
      const DescriptorMatrix& q = s ? derived : queries;
      return sequence_detector_table(
          q.rows(), n0,
          [&](std::size_t i, float* out) {
            costs.set_query(q, i);
            costs.costs(0, 0, n0, out);
          },
          kDetectorWindows, static_cast<std::size_t>(cfg.search.distinct_radius));
    };
  ctx.robustness = robustness_rows(
      runs, gt, cfg, streams,
      [&](const std::string& m, const DerivedStream& s) {
        const DescriptorMatrix q = derive_queries(queries, detour.empty() ? nullptr : &detour, s);
        return run_search_once(eval_method(m), map, q, cfg);
      },
      table_of);
  write_outputs(
      a, ctx, gt, runs, reports, [&](std::uint32_t s) { return map.sequence(s).name(); }, n0,
      [&](std::size_t q, float* out) {
        costs.set_query(queries, q);
        costs.costs(0, 0, n0, out);
      });
}

const RegisterCommand eval_command("eval", 60, [](CLI::App& app) {
  auto a = std::make_shared<EvalArgs>();
  auto* cmd = app.add_subcommand("eval", "Evaluate graph, exact, fi, ablem, seqslam (and fabmap) on one drive");
  cmd->add_option("--map", a->map, "Map directory (or --matrix)");
  cmd->add_option(
      "--query", a->query,
      "Query images (folder or list), a video, a ROS bag topic (drive.bag:/topic) or descriptors "
      "(.npy)");
  cmd->add_option(
      "--matrix", a->matrix,
      "Instead of --map/--query: a precomputed matrix (.npy or 'rows cols' text, rows = "
      "queries) for graph and exact");
  cmd->add_option("--matrix-values", a->matrix_kind, "cost or similarity (cost = 1 - s)")
      ->capture_default_str();
  cmd->add_option("--gt", a->truth.source,
                  "Ground truth: align:T (query k = frame k +- T), names (@utm image names), a matching-set CSV "
                  "(query_index,matching_ref_indices) or a query pose CSV (with --gt-radius)")
      ->capture_default_str();
  cmd->add_option("--gt-radius", a->truth.radius, "Metres for a pose CSV or names")->capture_default_str();
  cmd->add_option("--gt-sequence", a->truth.sequence, "Map sequence of align / CSV indices (default: the first)");
  cmd->add_flag("--gt-places", a->truth.places, "Widen the truth to every frame of the same map place");
  std::string defaults;
  for (const std::string& m : default_eval_methods()) defaults += (defaults.empty() ? "" : ",") + m;
  cmd->add_option("--methods", a->methods,
                  "Comma-separated methods of " + eval_method_names() + " (default " + defaults +
                      "; with --matrix " +
                      eval_method_names([](const EvalMethod& m) { return static_cast<bool>(m.run_matrix); }) +
                      "); --list-methods describes them");
  cmd->add_flag("--list-methods", a->list_methods,
                "Print the registered methods (name, description, what each needs) and exit");
  cmd->add_option("--speeds", a->speeds,
                  "Robustness: also run graph / exact on the drive played at these speeds "
                  "(query k = frame floor(k * s), e.g. 0.5,1.5,2,3)");
  cmd->add_option("--detour", a->detour,
                  "Robustness: also run graph / exact with queries A..B-1 (0-based, B exclusive) "
                  "replaced by --detour-images (no ground truth there)");
  cmd->add_option("--detour-images", a->detour_images,
                  "Frames the map does not hold, for --detour: images (folder or list) or .npy "
                  "(descriptors, or matrix rows with --matrix), used from the first");
  cmd->add_option("--out", a->out, "Output folder (required unless --list-methods)");
  cmd->add_option("--config", a->config, "Localizer YAML config (default: built-in defaults)");
  cmd->add_option("--ablem-length", a->ablem_length, "ABLE-M sequence length L")->capture_default_str();
  cmd->add_option("--seqslam-ds", a->seqslam_ds, "SeqSLAM trajectory length d_s")->capture_default_str();
  cmd->add_flag("--seqslam-online", a->seqslam_online,
                "SeqSLAM trajectories end at the query (default: centred, as the original)");
  cmd->add_flag("--no-sweep", a->no_sweep,
                "graph, exact, graph-fabmap: accuracy at the configured m only (no re-run per m)");
  cmd->add_option("--sweep-points", a->sweep_points, "Runs per method for graph / exact accuracy over m")
      ->capture_default_str();
  cmd->add_option("--matrix-side", a->matrix_side, "Largest side of the cost-matrix picture, pixels")
      ->capture_default_str()
      ->check(CLI::Range(16, 4000));
  cmd->add_flag("--matrix-jpeg", a->matrix_jpeg, "Cost-matrix picture as matrix.jpg (smaller) instead of PNG");
  cmd->add_option("--fabmap-model", a->fabmap_model, "FAB-MAP model (seqloc fabmap train) for fabmap, fabmap-group");
  cmd->add_option("--fabmap-config", a->fabmap_config, "Config with its fabmap section");
  cmd->add_option("--fabmap-colour-model", a->fabmap_colour_model,
                  "FAB-MAP model of the colour-constant stack, for fabmap-colour");
  cmd->add_option("--fabmap-colour-config", a->fabmap_colour_config, "Its config");
  cmd->add_option("--fabmap-group", a->fabmap_group,
                  "fabmap-group: N frames a place, a word present when seen T times (N:T)")
      ->capture_default_str();
  cmd->add_flag("--no-verify", a->no_verify, "Skip the map's checksums");
  add_recording_options(cmd, a->recorded);
  cmd->callback([a] { run_eval(*a); });
});

}  // namespace
}  // namespace seqloc::app
