#include "eval/eval_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "io/error.hpp"

namespace seqloc {

namespace {
void check_sizes(const GroundTruth& truth, std::size_t answers, const char* what) {
  if (truth.queries() != answers)
    throw make_error(what, std::to_string(answers) + " queries answered but the ground truth has " +
                               std::to_string(truth.queries()));
}

AccuracyCounts count(const GroundTruth& truth, const std::vector<Answer>& answers, bool use_m,
                     double m) {
  check_sizes(truth, answers.size(), "accuracy");
  AccuracyCounts c;
  for (std::size_t q = 0; q < answers.size(); ++q) {
    const Answer& a = answers[q];
    const bool answered = a.present && (!use_m || a.score <= m);
    const bool exists = truth.has_match(q);
    if (answered && exists) {
      if (truth.correct(q, a.match)) {
        c.tp += 1;
      } else {
        c.fp += 0.5;
        c.fn += 0.5;
      }
    } else if (answered) {
      c.fp += 1;
    } else if (exists) {
      c.fn += 1;
    } else {
      c.tn += 1;
    }
  }
  return c;
}

// Trapezoids over the points in order, from (0, first precision).
double pr_area(const std::vector<PRPoint>& pts) {
  if (pts.empty()) return 0;
  double area = 0, r0 = 0, p0 = pts.front().precision;
  for (const PRPoint& p : pts) {
    area += (p.recall - r0) * (p.precision + p0) / 2;
    r0 = p.recall;
    p0 = p.precision;
  }
  return area;
}

void finish_curve(PRCurve& c) {
  c.auc = pr_area(c.points);
  c.recall_at_full_precision = 0;
  for (const PRPoint& p : c.points)
    if (p.precision == 1.0) c.recall_at_full_precision = std::max(c.recall_at_full_precision, p.recall);
}
}  // namespace

double AccuracyCounts::accuracy() const {
  const double all = tp + tn + fp + fn;
  return all > 0 ? (tp + tn) / all : 0;
}

AccuracyCounts accuracy_counts(const GroundTruth& truth, const std::vector<Answer>& answers) {
  return count(truth, answers, false, 0);
}

AccuracyCounts accuracy_counts_at(const GroundTruth& truth, const std::vector<Answer>& answers,
                                  double m) {
  return count(truth, answers, true, m);
}

AccuracyCurve make_accuracy_curve(std::vector<AccuracyPoint> points) {
  AccuracyCurve c;
  c.points = std::move(points);
  for (std::size_t i = 1; i < c.points.size(); ++i)
    if (c.points[i].counts.accuracy() > c.points[c.best].counts.accuracy()) c.best = i;
  return c;
}

MRange good_m_range(const AccuracyCurve& curve, double tolerance) {
  MRange r;
  if (curve.points.empty()) return r;
  std::vector<std::pair<double, double>> v;  // (m, accuracy) ascending m
  for (const auto& p : curve.points) v.push_back({p.m, p.counts.accuracy()});
  std::stable_sort(v.begin(), v.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  r.best_m = curve.best_m();
  r.best_accuracy = curve.best_accuracy();
  std::size_t b = 0;
  while (b < v.size() && !(v[b].first == r.best_m && v[b].second == r.best_accuracy)) ++b;
  std::size_t lo = b, hi = b;
  while (lo > 0 && v[lo - 1].second >= r.best_accuracy - tolerance) --lo;
  while (hi + 1 < v.size() && v[hi + 1].second >= r.best_accuracy - tolerance) ++hi;
  r.low = v[lo].first;
  r.high = v[hi].first;
  return r;
}

AccuracyCurve accuracy_sweep(const GroundTruth& truth, const std::vector<Answer>& answers,
                             const std::vector<double>& ms) {
  check_sizes(truth, answers.size(), "accuracy sweep");
  // Sorted scores make each m one pass over the answers in score order.
  std::vector<std::size_t> order;
  for (std::size_t q = 0; q < answers.size(); ++q)
    if (answers[q].present) order.push_back(q);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return answers[a].score < answers[b].score;
  });
  // Start with nothing answered, then move queries from "unanswered" to "answered".
  AccuracyCounts base;
  for (std::size_t q = 0; q < answers.size(); ++q) (truth.has_match(q) ? base.fn : base.tn) += 1;
  std::vector<std::size_t> by_m(ms.size());
  std::iota(by_m.begin(), by_m.end(), 0);
  std::stable_sort(by_m.begin(), by_m.end(), [&](std::size_t a, std::size_t b) { return ms[a] < ms[b]; });
  std::vector<AccuracyPoint> pts(ms.size());
  std::size_t next = 0;
  for (std::size_t k : by_m) {
    while (next < order.size() && answers[order[next]].score <= ms[k]) {
      const std::size_t q = order[next++];
      if (truth.has_match(q)) {
        base.fn -= 1;
        if (truth.correct(q, answers[q].match)) {
          base.tp += 1;
        } else {
          base.fp += 0.5;
          base.fn += 0.5;
        }
      } else {
        base.tn -= 1;
        base.fp += 1;
      }
    }
    pts[k] = {ms[k], base};
  }
  return make_accuracy_curve(std::move(pts));
}

std::vector<double> sweep_thresholds(const std::vector<Answer>& answers, std::size_t max_points) {
  std::vector<double> s;
  for (const Answer& a : answers)
    if (a.present) s.push_back(a.score);
  std::sort(s.begin(), s.end());
  s.erase(std::unique(s.begin(), s.end()), s.end());
  if (max_points > 1 && s.size() > max_points - 1) {
    std::vector<double> picked;
    const std::size_t k = max_points - 1;
    for (std::size_t i = 0; i < k; ++i) picked.push_back(s[i * (s.size() - 1) / (k - 1 ? k - 1 : 1)]);
    picked.erase(std::unique(picked.begin(), picked.end()), picked.end());
    s = std::move(picked);
  }
  const double below = s.empty() ? 0.0 : s.front() - std::max(1.0, std::fabs(s.front())) * 1e-3;
  s.insert(s.begin(), below);
  return s;
}

PRCurve precision_recall(const GroundTruth& truth, const std::vector<Answer>& answers) {
  check_sizes(truth, answers.size(), "precision-recall");
  std::vector<std::size_t> order;
  for (std::size_t q = 0; q < answers.size(); ++q)
    if (answers[q].present) order.push_back(q);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return answers[a].score < answers[b].score;
  });
  const double with_truth = static_cast<double>(truth.queries_with_match());
  PRCurve c;
  std::size_t accepted = 0, correct = 0;
  for (std::size_t i = 0; i < order.size();) {
    const double t = answers[order[i]].score;
    for (; i < order.size() && answers[order[i]].score == t; ++i) {
      ++accepted;
      correct += truth.correct(order[i], answers[order[i]].match);
    }
    c.points.push_back({t, static_cast<double>(correct) / static_cast<double>(accepted),
                        with_truth > 0 ? static_cast<double>(correct) / with_truth : 0.0});
  }
  finish_curve(c);
  return c;
}

PRCurve at_least_one_pr(const GroundTruth& truth,
                        const std::vector<std::vector<ScoredMatch>>& matches) {
  check_sizes(truth, matches.size(), "at-least-one precision-recall");
  struct Item {
    double score;
    std::size_t query;
    bool correct;
  };
  std::vector<Item> items;
  for (std::size_t q = 0; q < matches.size(); ++q)
    for (const ScoredMatch& m : matches[q]) items.push_back({m.score, q, truth.correct(q, m.ref)});
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.score < b.score; });
  std::vector<bool> recalled(matches.size(), false);
  const double with_truth = static_cast<double>(truth.queries_with_match());
  PRCurve c;
  std::size_t accepted = 0, correct = 0, queries = 0;
  for (std::size_t i = 0; i < items.size();) {
    const double t = items[i].score;
    for (; i < items.size() && items[i].score == t; ++i) {
      ++accepted;
      if (items[i].correct) {
        ++correct;
        if (!recalled[items[i].query]) {
          recalled[items[i].query] = true;
          ++queries;
        }
      }
    }
    c.points.push_back({t, static_cast<double>(correct) / static_cast<double>(accepted),
                        with_truth > 0 ? static_cast<double>(queries) / with_truth : 0.0});
  }
  finish_curve(c);
  return c;
}

std::string to_string(NoTruthRule rule) {
  return rule == NoTruthRule::Drop ? "queries without ground truth dropped"
                                   : "queries without ground truth counted as misses";
}

std::vector<double> recall_at_n(const GroundTruth& truth,
                                const std::vector<std::vector<FrameRef>>& ranked,
                                const std::vector<std::size_t>& ns, NoTruthRule rule) {
  check_sizes(truth, ranked.size(), "recall@N");
  std::vector<double> out;
  for (std::size_t n : ns) {
    std::size_t hits = 0, total = 0;
    for (std::size_t q = 0; q < ranked.size(); ++q) {
      if (!truth.has_match(q)) {
        total += rule == NoTruthRule::Miss;
        continue;
      }
      ++total;
      const std::size_t k = std::min(n, ranked[q].size());
      for (std::size_t i = 0; i < k; ++i)
        if (truth.correct(q, ranked[q][i])) {
          ++hits;
          break;
        }
    }
    out.push_back(total ? static_cast<double>(hits) / static_cast<double>(total) : 0.0);
  }
  return out;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

TimeStats time_stats(const std::vector<double>& seconds) {
  TimeStats t;
  t.count = seconds.size();
  if (seconds.empty()) return t;
  t.mean = std::accumulate(seconds.begin(), seconds.end(), 0.0) / static_cast<double>(seconds.size());
  t.median = percentile(seconds, 0.5);
  t.p95 = percentile(seconds, 0.95);
  t.p99 = percentile(seconds, 0.99);
  return t;
}

}  // namespace seqloc
