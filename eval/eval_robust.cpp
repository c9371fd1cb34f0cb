#include "eval/eval_robust.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <sstream>

#include "io/error.hpp"
#include <nlohmann/json.hpp>

namespace seqloc {

std::vector<double> parse_speeds(const std::string& text, const std::string& option) {
  std::vector<double> out;
  std::string item;
  std::stringstream ss(text);
  while (std::getline(ss, item, ',')) {
    const auto a = item.find_first_not_of(' ');
    const auto b = item.find_last_not_of(' ');
    item = a == std::string::npos ? "" : item.substr(a, b - a + 1);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v))
      throw make_error(option, "'" + item + "' in '" + text + "' is not a number");
    if (!(v > 0) || v < 0.01 || v > 1000)
      throw make_error(
          option, "speed '" + item + "' must be > 0: 0.01 .. 1000 frames of the drive per query");
    out.push_back(v);
  }
  if (out.empty()) throw make_error(option, "no speed given (e.g. 0.5,1.5,2,3)");
  return out;
}

DerivedStream speed_stream(std::size_t queries, double speed) {
  if (!(speed >= 0.01) || !(speed <= 1000))
    throw make_error("--speeds", "speed must be > 0: 0.01 .. 1000 frames of the drive per query");
  if (queries == 0) throw make_error("--speeds", "the drive has no queries");
  DerivedStream s;
  std::ostringstream name;
  name << "speed " << speed;
  s.name = name.str();
  for (std::size_t k = 0;; ++k) {
    const double at = std::floor(static_cast<double>(k) * speed + 1e-9);
    if (at >= static_cast<double>(queries)) break;
    s.picks.push_back({false, static_cast<std::size_t>(at)});
  }
  return s;
}

namespace {
std::size_t parse_count(const std::string& t, const std::string& option, const std::string& text) {
  if (t.empty() || t.find_first_not_of("0123456789") != std::string::npos || t.size() > 12)
    throw make_error(option, "'" + text + "' is not A:B (0-based query indices, B exclusive)");
  return static_cast<std::size_t>(std::stoull(t));
}
}  // namespace

DetourSpec parse_detour(const std::string& text, const std::string& option) {
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    throw make_error(option, "'" + text + "' is not A:B (0-based query indices, B exclusive)");
  DetourSpec d;
  d.first = parse_count(text.substr(0, colon), option, text);
  d.end = parse_count(text.substr(colon + 1), option, text);
  if (d.end <= d.first)
    throw make_error(option,
                     "'" + text + "': B must be greater than A (queries A .. B-1 are replaced)");
  return d;
}

std::vector<DetourSpec> parse_detours(const std::string& text, const std::string& option) {
  if (text.empty() || text.front() == ',' || text.back() == ',')
    throw make_error(option, "'" + text +
                                 "' is not A:B or a list A:B,C:D (0-based query "
                                 "indices, B exclusive)");
  std::vector<DetourSpec> out;
  std::string item;
  std::stringstream ss(text);
  while (std::getline(ss, item, ',')) out.push_back(parse_detour(item, option));
  return out;
}

DerivedStream detour_stream(std::size_t queries, const DetourSpec& d, std::size_t detour_frames) {
  if (d.end <= d.first) throw make_error("--detour", "B must be greater than A");
  if (d.end > queries)
    throw make_error("--detour", std::to_string(d.first) + ":" + std::to_string(d.end) +
                                     " reaches beyond the drive's " + std::to_string(queries) +
                                     " queries");
  if (detour_frames < d.length())
    throw make_error("--detour-images", "has " + std::to_string(detour_frames) +
                                            " frames, the detour " + std::to_string(d.first) + ":" +
                                            std::to_string(d.end) + " needs " +
                                            std::to_string(d.length()));
  DerivedStream s;
  s.name = "detour " + std::to_string(d.first) + ":" + std::to_string(d.end);
  s.picks.resize(queries);
  for (std::size_t k = 0; k < queries; ++k)
    s.picks[k] = k >= d.first && k < d.end ? StreamPick{true, k - d.first} : StreamPick{false, k};
  return s;
}

GroundTruth derive_truth(const GroundTruth& truth, const DerivedStream& s) {
  GroundTruth gt;
  gt.rule = truth.rule + "; " + s.name + " (truth carried along, detour frames off the map)";
  gt.matches.resize(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) {
    const StreamPick& p = s.picks[k];
    if (p.detour) continue;
    if (p.index >= truth.queries())
      throw make_error(s.name, "query " + std::to_string(p.index) +
                                   " lies beyond the ground truth's " +
                                   std::to_string(truth.queries()) + " queries");
    gt.matches[k] = truth.matches[p.index];
  }
  return gt;
}

DescriptorMatrix derive_queries(const DescriptorMatrix& drive, const DescriptorMatrix* detour,
                                const DerivedStream& s) {
  if (detour && (detour->kind() != drive.kind() || detour->dims() != drive.dims()))
    throw make_error("--detour-images", "descriptors are " + to_string(detour->kind()) + " x" +
                                            std::to_string(detour->dims()) +
                                            " but the query's are " + to_string(drive.kind()) +
                                            " x" + std::to_string(drive.dims()));
  DescriptorMatrix out = drive.is_binary() ? DescriptorMatrix::binary(s.size(), drive.dims())
                                           : DescriptorMatrix::floats(s.size(), drive.dims());
  const std::size_t bytes = drive.row_bytes();
  for (std::size_t k = 0; k < s.size(); ++k) {
    const StreamPick& p = s.picks[k];
    const DescriptorMatrix* src = p.detour ? detour : &drive;
    if (!src) throw make_error(s.name, "detour frames are needed (--detour-images)");
    if (p.index >= src->rows())
      throw make_error(p.detour ? "--detour-images" : s.name,
                       "row " + std::to_string(p.index) + " beyond " + std::to_string(src->rows()));
    if (drive.is_binary())
      std::memcpy(out.mutable_code(k), src->code(p.index), bytes);
    else
      std::memcpy(out.mutable_vec(k), src->vec(p.index), bytes);
  }
  return out;
}

MatrixCosts derive_matrix(const MatrixCosts& drive, const MatrixCosts* detour,
                          const DerivedStream& s) {
  if (detour && detour->cols() != drive.cols())
    throw make_error("--detour-images", "matrix has " + std::to_string(detour->cols()) +
                                            " columns, the query matrix " +
                                            std::to_string(drive.cols()));
  const std::size_t cols = drive.cols();
  std::vector<float> v(s.size() * cols);
  for (std::size_t k = 0; k < s.size(); ++k) {
    const StreamPick& p = s.picks[k];
    const MatrixCosts* src = p.detour ? detour : &drive;
    if (!src) throw make_error(s.name, "detour rows are needed (--detour-images)");
    if (p.index >= src->rows())
      throw make_error(p.detour ? "--detour-images" : s.name,
                       "row " + std::to_string(p.index) + " beyond " + std::to_string(src->rows()));
    std::memcpy(v.data() + k * cols, src->row_values(p.index), cols * sizeof(float));
  }
  return MatrixCosts(s.size(), cols, std::move(v), MatrixCosts::Values::Cost);
}

Recovery recovery_counts(const GroundTruth& truth, const std::vector<Answer>& decided) {
  if (decided.size() != truth.queries())
    throw Error("recovery: " + std::to_string(decided.size()) + " answers for " +
                std::to_string(truth.queries()) + " queries of ground truth");
  Recovery r;
  const std::size_t n = decided.size();
  double sum = 0;
  for (std::size_t k = 1; k < n; ++k) {
    if (!truth.has_match(k) || truth.has_match(k - 1)) continue;
    ++r.returns;
    std::size_t j = k;
    bool right = false;
    for (; j < n && truth.has_match(j); ++j)
      if (decided[j].present && truth.correct(j, decided[j].match)) {
        right = true;
        break;
      }
    const std::size_t count = j - k;
    r.unrecovered += !right;
    r.counts.push_back(count);
    r.max = std::max(r.max, count);
    sum += static_cast<double>(count);
  }
  if (r.returns) r.mean = sum / static_cast<double>(r.returns);
  return r;
}

SequenceDetectorTable sequence_detector_table(
    std::size_t queries, std::size_t frames, const std::function<void(std::size_t, float*)>& row_of,
    std::size_t windows, std::size_t distinct) {
  if (windows == 0 || frames == 0)
    throw Error("sequence detector: needs at least one window and one map frame");
  constexpr double kInf = std::numeric_limits<double>::infinity();
  SequenceDetectorTable t;
  t.queries = queries;
  t.windows = windows;
  t.best.assign(queries * windows, 0);
  t.gap.assign(queries * windows, std::numeric_limits<float>::quiet_NaN());
  std::vector<float> raw(frames);
  std::vector<double> z(frames);
  // sums[k - 1][r]: the window-k sum of z along the speed-1 sequence ending at frame r, at the
  // previous query (prev) and at this one (cur); +inf where the window does not fit.
  std::vector<std::vector<double>> prev(windows, std::vector<double>(frames, kInf)), cur = prev;
  for (std::size_t q = 0; q < queries; ++q) {
    row_of(q, raw.data());
    double sum = 0, ss = 0;
    for (std::size_t r = 0; r < frames; ++r) {
      if (!std::isfinite(raw[r]))
        throw Error("sequence detector: query " + std::to_string(q) +
                    " has a non-finite cost at frame " + std::to_string(r));
      sum += raw[r];
    }
    const double mean = sum / static_cast<double>(frames);
    for (std::size_t r = 0; r < frames; ++r) ss += (raw[r] - mean) * (raw[r] - mean);
    const double sd = std::sqrt(ss / static_cast<double>(frames));
    for (std::size_t r = 0; r < frames; ++r) z[r] = sd > 0 ? (raw[r] - mean) / sd : 0.0;
    for (std::size_t k = 1; k <= windows; ++k) {
      std::vector<double>& c = cur[k - 1];
      if (k == 1) {
        c = z;
      } else {
        const std::vector<double>& p = prev[k - 2];
        c[0] = kInf;
        for (std::size_t r = 1; r < frames; ++r) c[r] = p[r - 1] + z[r];
      }
      if (k > q + 1 || k > frames) continue;
      std::size_t at = 0;
      for (std::size_t r = 1; r < frames; ++r)
        if (c[r] < c[at]) at = r;
      double second = kInf;
      for (std::size_t r = 0; r < frames; ++r) {
        const std::size_t d = r > at ? r - at : at - r;
        if (d > distinct && c[r] < second) second = c[r];
      }
      t.best[q * windows + k - 1] = static_cast<std::uint32_t>(at);
      t.gap[q * windows + k - 1] = std::isinf(second) ? std::numeric_limits<float>::infinity()
                                                      : static_cast<float>(second - c[at]);
    }
    std::swap(prev, cur);
  }
  return t;
}

DetectorReference detector_reference(const SequenceDetectorTable& table, const GroundTruth& truth,
                                     double false_alarm_budget, std::uint32_t sequence) {
  if (table.queries != truth.queries())
    throw Error("sequence detector: a table of " + std::to_string(table.queries) +
                " queries for a truth of " + std::to_string(truth.queries()));
  DetectorReference best;
  const std::size_t n = truth.queries(), w = table.windows;
  std::vector<std::size_t> returns, off;
  for (std::size_t q = 0; q < n; ++q) {
    if (!truth.has_match(q))
      off.push_back(q);
    else if (q > 0 && !truth.has_match(q - 1))
      returns.push_back(q);
  }
  if (returns.empty()) return best;
  const double budget = std::clamp(false_alarm_budget, 0.0, 1.0);
  const auto allowed =
      static_cast<std::size_t>(std::floor(budget * static_cast<double>(off.size()) + 1e-9));
  std::vector<float> g;
  for (std::size_t k = 1; k <= w; ++k) {
    // The lowest threshold that fires on at most `allowed` off-map queries: fire above the
    // (allowed + 1)-th largest gap there (everywhere a window fits when that many fit).
    g.clear();
    for (std::size_t q : off) {
      const float v = table.gap[q * w + k - 1];
      if (!std::isnan(v)) g.push_back(v);
    }
    float cut = -std::numeric_limits<float>::infinity();
    if (g.size() > allowed) {
      std::nth_element(g.begin(), g.begin() + static_cast<std::ptrdiff_t>(allowed), g.end(),
                       std::greater<float>());
      cut = g[allowed];
    }
    auto fires = [&](std::size_t q) {
      const float v = table.gap[q * w + k - 1];
      return !std::isnan(v) && v > cut;
    };
    std::size_t alarms = 0;
    for (std::size_t q : off) alarms += fires(q);
    double sum = 0;
    for (std::size_t b : returns) {
      std::size_t j = b;
      for (; j < n && truth.has_match(j); ++j)
        if (fires(j) && truth.correct(j, FrameRef{sequence, table.best[j * w + k - 1]})) break;
      sum += static_cast<double>(j - b);
    }
    const double mean = sum / static_cast<double>(returns.size());
    if (std::isnan(best.recover_mean) || mean < best.recover_mean) {
      best.recover_mean = mean;
      best.window = k;
      best.threshold = cut;
      best.false_alarms = off.empty()
                              ? std::numeric_limits<double>::quiet_NaN()
                              : static_cast<double>(alarms) / static_cast<double>(off.size());
    }
  }
  return best;
}

RobustnessRow robustness_row(const std::string& stream, const GroundTruth& truth,
                             const MethodRun& run, double configured_m,
                             const DerivedStream* derived) {
  if (!run.decides) throw Error("robustness: " + run.name + " makes no match / no-match decision");
  if (run.decided.size() != truth.queries())
    throw Error("robustness: " + run.name + " answered " + std::to_string(run.decided.size()) +
                " queries of a stream of " + std::to_string(truth.queries()));
  RobustnessRow r;
  r.stream = stream;
  r.method = run.name;
  r.queries = truth.queries();
  r.configured_m = configured_m;
  std::size_t hidden_off = 0, right_on = 0;
  for (std::size_t q = 0; q < r.queries; ++q) {
    const Answer& a = run.decided[q];
    if (truth.has_match(q)) {
      ++r.on_map;
      right_on += a.present && truth.correct(q, a.match);
    } else {
      ++r.off_map;
      hidden_off += !a.present;
    }
  }
  if (r.off_map)
    r.off_map_no_match = static_cast<double>(hidden_off) / static_cast<double>(r.off_map);
  if (r.on_map) r.on_map_right = static_cast<double>(right_on) / static_cast<double>(r.on_map);
  if (derived != nullptr) {
    if (derived->size() != r.queries)
      throw Error("robustness: stream " + derived->name + " has " +
                  std::to_string(derived->size()) + " queries, its truth " +
                  std::to_string(r.queries));
    std::size_t detour = 0, hidden = 0;
    for (std::size_t q = 0; q < r.queries; ++q)
      if (derived->picks[q].detour) {
        ++detour;
        hidden += !run.decided[q].present;
      }
    if (detour) r.detour_no_match = static_cast<double>(hidden) / static_cast<double>(detour);
  }
  r.accuracy = accuracy_counts(truth, run.decided).accuracy();
  r.recovery = recovery_counts(truth, run.decided);
  const PRCurve pr = precision_recall(truth, scored_answers(run));
  r.pr_auc = pr.auc;
  r.recall_at_full_precision = pr.recall_at_full_precision;
  return r;
}

namespace {
std::string cell(double v) {
  if (!std::isfinite(v)) return "";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}
std::string fmt(double v, int d = 3) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", d, v);
  return b;
}
}  // namespace

std::string robustness_csv(const std::vector<RobustnessRow>& rows) {
  std::ostringstream o;
  o << "stream,method,queries,off_map,on_map,accuracy,off_map_no_match,on_map_right,returns,"
       "unrecovered,recover_mean,recover_max,pr_auc,recall_at_100_precision,detour_no_match,"
       "reference_recover,reference_window\n";
  for (const RobustnessRow& r : rows) {
    const bool rec = r.recovery.returns > 0;
    o << r.stream << "," << r.method << "," << r.queries << "," << r.off_map << "," << r.on_map
      << "," << cell(r.accuracy) << "," << cell(r.off_map_no_match) << "," << cell(r.on_map_right)
      << "," << r.recovery.returns << "," << r.recovery.unrecovered << "," << cell(r.recovery.mean)
      << "," << (rec ? std::to_string(r.recovery.max) : "") << "," << cell(r.pr_auc) << ","
      << cell(r.recall_at_full_precision) << "," << cell(r.detour_no_match) << ","
      << cell(r.reference.recover_mean) << ","
      << (std::isnan(r.reference.recover_mean) ? "" : std::to_string(r.reference.window)) << "\n";
  }
  return o.str();
}

nlohmann::ordered_json robustness_json(const std::vector<RobustnessRow>& rows) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const RobustnessRow& r : rows) {
    const bool rec = r.recovery.returns > 0;
    out.push_back(
        {{"stream", r.stream},
         {"method", r.method},
         {"queries", r.queries},
         {"off_map", r.off_map},
         {"on_map", r.on_map},
         {"configured_m", r.configured_m},
         {"accuracy", r.accuracy},
         {"off_map_no_match", r.off_map_no_match},  // NaN is written as null
         {"on_map_right", r.on_map_right},
         {"returns", r.recovery.returns},
         {"unrecovered", r.recovery.unrecovered},
         {"recover_mean", r.recovery.mean},
         {"recover_max", rec ? nlohmann::ordered_json(r.recovery.max) : nlohmann::ordered_json()},
         {"pr_auc", r.pr_auc},
         {"recall_at_100_precision", r.recall_at_full_precision},
         {"detour_no_match", r.detour_no_match},
         {"reference_recover", r.reference.recover_mean},
         {"reference_window", std::isnan(r.reference.recover_mean)
                                  ? nlohmann::ordered_json()
                                  : nlohmann::ordered_json(r.reference.window)},
         {"reference_threshold", r.reference.threshold},
         {"reference_false_alarms", r.reference.false_alarms}});
  }
  return out;
}

std::string robustness_markdown(const std::vector<RobustnessRow>& rows) {
  std::ostringstream o;
  o << "## Robustness\n\n"
    << "| stream | method | queries | off map | accuracy | off-map answered no match | the "
       "detour's own: no match | on-map right | "
       "returns | queries to recover (mean / max) | reference: queries to recover (window) | "
       "PR AUC | R@100%P |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const RobustnessRow& r : rows) {
    const bool rec = r.recovery.returns > 0;
    o << "| " << r.stream << " | " << r.method << " | " << r.queries << " | " << r.off_map << " | "
      << fmt(r.accuracy) << " | " << fmt(r.off_map_no_match) << " | " << fmt(r.detour_no_match)
      << " | " << fmt(r.on_map_right) << " | " << r.recovery.returns
      << (r.recovery.unrecovered ? " (" + std::to_string(r.recovery.unrecovered) + " unrecovered)"
                                 : "")
      << " | " << (rec ? fmt(r.recovery.mean, 1) + " / " + std::to_string(r.recovery.max) : "-")
      << " | "
      << (std::isnan(r.reference.recover_mean)
              ? std::string("-")
              : fmt(r.reference.recover_mean, 1) + " (" + std::to_string(r.reference.window) + ")")
      << " | " << fmt(r.pr_auc) << " | " << fmt(r.recall_at_full_precision) << " |\n";
  }
  o << "\nEach row is one query stream at the configured m (no sweep): \"speed s\" plays query "
       "k = drive frame floor(k * s), its truth carried along; \"detour A:B\" replaces queries "
       "A .. B-1 by frames the map does not hold (no truth). Off map = queries without truth. "
       "Accuracy is paper 001's of the method's own decisions; off-map answered no match = "
       "hidden answers / off-map queries (the detour's own: among the queries the detour "
       "put in only); on-map right = real answers inside the truth / "
       "on-map queries; queries to recover = per return to the map, the queries from the first "
       "on-map one until the first right answer (0 = right at once; an unrecovered return "
       "counts its stretch); the reference: the same count for a plain sequence detector at the "
       "row's own off-map false alarms (z-scored costs summed along speed-1 sequences of its "
       "last k queries, answering where the lowest sum beats every other place by a "
       "threshold; window k and threshold chosen in hindsight, docs/evaluation.md). PR scores a "
       "real answer 1 - confidence and a hidden one "
       "1 + confidence (lower = better).\n";
  return o.str();
}

}  // namespace seqloc
