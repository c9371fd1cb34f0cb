#include "eval/eval_baselines.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "engine/localizer.hpp"
#include "features/sequence_distance.hpp"
#include "graph/cost_sources.hpp"
#include "graph/exact_search.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::vector<const DescriptorMatrix*> sequences_of(const Map& map) {
  std::vector<const DescriptorMatrix*> s;
  for (const auto& q : map.sequences()) s.push_back(&q.descriptors());
  return s;
}

void check_queries(const Map& map, const DescriptorMatrix& q, const char* method) {
  if (map.frame_count() == 0) throw make_error(method, "the map has no frames");
  const DescriptorMatrix& r = map.sequence(0).descriptors();
  if (q.kind() != r.kind() || q.dims() != r.dims())
    throw make_error(method, "query descriptors are " + to_string(q.kind()) + " x" +
                                 std::to_string(q.dims()) + " but the map's are " +
                                 to_string(r.kind()) + " x" + std::to_string(r.dims()));
}

// Best and k lowest of one row over the map's columns (ties: lower column first).
void rank_row(const std::vector<double>& row, const std::vector<FrameRef>& cols, std::size_t k,
              Answer& best, std::vector<ScoredMatch>& ranked) {
  std::vector<std::size_t> idx(row.size());
  std::iota(idx.begin(), idx.end(), 0);
  const std::size_t kk = std::min(k, idx.size());
  std::partial_sort(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(kk), idx.end(),
                    [&](std::size_t a, std::size_t b) {
                      return row[a] != row[b] ? row[a] < row[b] : a < b;
                    });
  ranked.clear();
  for (std::size_t i = 0; i < kk; ++i)
    if (std::isfinite(row[idx[i]])) ranked.push_back({cols[idx[i]], row[idx[i]]});
  best = ranked.empty() ? Answer{} : Answer{true, ranked[0].ref, ranked[0].score};
}

MethodRun start(const char* name, std::size_t queries) {
  MethodRun run;
  run.name = name;
  run.best.resize(queries);
  run.ranked.resize(queries);
  run.seconds.resize(queries);
  return run;
}
}  // namespace

std::vector<FrameRef> map_columns(const Map& map) {
  std::vector<FrameRef> c;
  c.reserve(map.frame_count());
  for (std::size_t t = 0; t < map.sequence_count(); ++t)
    for (std::size_t j = 0; j < map.sequence(t).size(); ++j)
      c.push_back({static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(j)});
  return c;
}

MethodRun run_fi(const Map& map, const DescriptorMatrix& queries, FloatMetric metric,
                 std::size_t k) {
  check_queries(map, queries, "fi");
  const auto cols = map_columns(map);
  DescriptorCosts costs(sequences_of(map), metric);
  MethodRun run = start("fi", queries.rows());
  std::vector<float> buf;
  std::vector<double> row(cols.size());
  for (std::size_t q = 0; q < queries.rows(); ++q) {
    const auto t0 = Clock::now();
    costs.set_query(queries, q);
    std::size_t at = 0;
    for (std::size_t t = 0; t < map.sequence_count(); ++t) {
      const auto n = static_cast<std::uint32_t>(map.sequence(t).size());
      buf.resize(n);
      costs.costs(static_cast<std::uint32_t>(t), 0, n, buf.data());
      for (std::uint32_t j = 0; j < n; ++j) row[at++] = buf[j];
    }
    rank_row(row, cols, k, run.best[q], run.ranked[q]);
    run.seconds[q] = since(t0);
    run.evaluations += cols.size();
  }
  return run;
}

MethodRun run_ablem(const Map& map, const DescriptorMatrix& queries, std::size_t length,
                    std::size_t k) {
  check_queries(map, queries, "ablem");
  if (!queries.is_binary()) throw Error("ablem: ABLE-M needs binary descriptors");
  if (length == 0) throw Error("ablem: sequence length must be > 0");
  // The streams keep `length` rows of sums per map frame: a length beyond the drive can
  // never fill and would only allocate (10^6 on 100 queries: 7 GB).
  if (length > queries.rows())
    throw Error("ablem: sequence length " + std::to_string(length) + " is longer than the " +
                std::to_string(queries.rows()) + " queries");
  const auto cols = map_columns(map);
  std::vector<SequenceDistanceStream> streams;
  for (const auto& s : map.sequences()) streams.emplace_back(s.descriptors(), length);
  MethodRun run = start("ablem", queries.rows());
  std::vector<double> row(cols.size());
  for (std::size_t q = 0; q < queries.rows(); ++q) {
    const auto t0 = Clock::now();
    std::size_t at = 0;
    for (auto& st : streams) {
      const auto& s = st.push(queries.code(q));
      for (std::uint32_t v : s)
        row[at++] = v == kInvalidSequenceDistance ? std::numeric_limits<double>::infinity()
                                                  : static_cast<double>(v);
    }
    rank_row(row, cols, k, run.best[q], run.ranked[q]);
    run.seconds[q] = since(t0);
    run.evaluations += cols.size();
  }
  return run;
}

void SeqSlamConfig::validate() const {
  if (contrast_window < 1) throw Error("seqslam: contrast_window must be >= 1");
  if (ds < 1) throw Error("seqslam: ds must be >= 1");
  if (!(v_min > 0) || !(v_max >= v_min) || !(v_step > 0))
    throw Error("seqslam: need 0 < v_min <= v_max and v_step > 0");
  if (match_window < 0) throw Error("seqslam: match_window must be >= 0");
}

std::vector<float> seqslam_enhance(const std::vector<float>& d, std::size_t rows,
                                   std::size_t cols, int window) {
  // For each reference frame j: (d - mean) / std over reference frames j - w/2 .. j + w/2
  // (clipped), per query; the sample standard deviation (n - 1), 0 where it is 0.
  std::vector<float> out(d.size());
  const std::ptrdiff_t half = window / 2;
  for (std::size_t q = 0; q < rows; ++q) {
    const float* r = d.data() + q * cols;
    for (std::size_t j = 0; j < cols; ++j) {
      const std::ptrdiff_t a = std::max<std::ptrdiff_t>(0, static_cast<std::ptrdiff_t>(j) - half);
      const std::ptrdiff_t b = std::min<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(cols) - 1,
                                                        static_cast<std::ptrdiff_t>(j) + half);
      double sum = 0, sq = 0;
      for (std::ptrdiff_t i = a; i <= b; ++i) sum += r[i];
      const double n = static_cast<double>(b - a + 1), mean = sum / n;
      for (std::ptrdiff_t i = a; i <= b; ++i) sq += (r[i] - mean) * (r[i] - mean);
      const double sd = n > 1 ? std::sqrt(sq / (n - 1)) : 0.0;
      out[q * cols + j] = sd > 0 ? static_cast<float>((r[j] - mean) / sd) : 0.0f;
    }
  }
  return out;
}

MethodRun run_seqslam(const Map& map, const DescriptorMatrix& queries, const SeqSlamConfig& cfg,
                      FloatMetric metric, std::size_t k) {
  check_queries(map, queries, "seqslam");
  cfg.validate();
  const std::size_t nq = queries.rows();
  MethodRun run = start("seqslam", nq);
  std::vector<int> moves;  // integer frame moves over d_s queries
  for (double v = cfg.v_min; v <= cfg.v_max + 1e-9; v += cfg.v_step)
    moves.push_back(static_cast<int>(std::lround(v * cfg.ds)));
  moves.erase(std::unique(moves.begin(), moves.end()), moves.end());
  // Per sequence: the difference matrix (timed per query row), enhanced, shifted >= 0.
  DescriptorCosts costs(sequences_of(map), metric);
  std::vector<std::vector<float>> dd(map.sequence_count());
  float lowest = std::numeric_limits<float>::infinity();
  for (std::size_t t = 0; t < map.sequence_count(); ++t) {
    const auto n = static_cast<std::uint32_t>(map.sequence(t).size());
    std::vector<float> d(nq * n);
    for (std::size_t q = 0; q < nq; ++q) {
      const auto t0 = Clock::now();
      costs.set_query(queries, q);
      costs.costs(static_cast<std::uint32_t>(t), 0, n, d.data() + q * n);
      run.seconds[q] += since(t0);
    }
    const auto t0 = Clock::now();
    dd[t] = seqslam_enhance(d, nq, n, cfg.contrast_window);
    const double per = nq ? since(t0) / static_cast<double>(nq) : 0;
    for (double& s : run.seconds) s += per;
    for (float v : dd[t]) lowest = std::min(lowest, v);
    run.evaluations += nq * n;
  }
  for (auto& m : dd)
    for (float& v : m) v -= lowest;
  const std::ptrdiff_t back = cfg.centred ? cfg.ds / 2 : cfg.ds;  // queries before q
  for (std::size_t q = 0; q < nq; ++q) {
    const auto t0 = Clock::now();
    const std::ptrdiff_t first = static_cast<std::ptrdiff_t>(q) - back;
    if (first < 0 || first + cfg.ds >= static_cast<std::ptrdiff_t>(nq)) {
      run.seconds[q] += since(t0);
      continue;  // no full trajectory: no answer
    }
    // Score of each start s (min over velocities) and the frame it passes at query q.
    struct Cand {
      double score;
      std::uint32_t seq, start, at_query;
    };
    std::vector<Cand> all;
    for (std::size_t t = 0; t < dd.size(); ++t) {
      const std::size_t n = map.sequence(t).size();
      const float* m = dd[t].data();
      for (std::size_t s = 0; s < n; ++s) {
        double best = std::numeric_limits<double>::infinity();
        std::size_t at = s;
        for (int move : moves) {
          double sum = 0;
          for (int i = 0; i <= cfg.ds; ++i) {
            const std::size_t j = std::min(n - 1, s + static_cast<std::size_t>(i * move / cfg.ds));
            sum += m[static_cast<std::size_t>(first + i) * n + j];
          }
          if (sum < best) {
            best = sum;
            at = std::min(n - 1, s + static_cast<std::size_t>(back * move / cfg.ds));
          }
        }
        all.push_back({best, static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(s),
                       static_cast<std::uint32_t>(at)});
      }
    }
    std::size_t b = 0;
    for (std::size_t i = 1; i < all.size(); ++i)
      if (all[i].score < all[b].score) b = i;
    double second = std::numeric_limits<double>::infinity();
    const std::ptrdiff_t half = cfg.match_window / 2;
    for (const Cand& c : all) {
      const bool near = c.seq == all[b].seq &&
                        std::abs(static_cast<std::ptrdiff_t>(c.start) -
                                 static_cast<std::ptrdiff_t>(all[b].start)) <= half;
      if (!near) second = std::min(second, c.score);
    }
    const double denom = std::isfinite(second) && second > 0 ? second : 1.0;
    std::vector<std::size_t> idx(all.size());
    std::iota(idx.begin(), idx.end(), 0);
    const std::size_t kk = std::min(k, idx.size());
    std::partial_sort(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(kk), idx.end(),
                      [&](std::size_t x, std::size_t y) {
                        return all[x].score != all[y].score ? all[x].score < all[y].score : x < y;
                      });
    for (std::size_t i = 0; i < kk; ++i)
      run.ranked[q].push_back({{all[idx[i]].seq, all[idx[i]].at_query}, all[idx[i]].score / denom});
    run.best[q] = {true, {all[b].seq, all[b].at_query}, all[b].score / denom};
    run.seconds[q] += since(t0);
  }
  return run;
}

namespace {
std::vector<ScoredMatch> ranked_matches(const std::vector<Hypothesis>& h) {
  std::vector<ScoredMatch> out;
  out.reserve(h.size());
  for (const Hypothesis& x : h) out.push_back({x.ref, x.cost});
  return out;
}
}  // namespace

namespace {
// The Localizer over `n` queries, `next(loc, q)` giving query q's result.
template <typename Next>
MethodRun run_localizer(Localizer& loc, std::size_t n, std::size_t k, Next next) {
  std::vector<Hypothesis> hyp;
  MethodRun run = start("graph", n);
  run.decides = true;
  run.decided.resize(n);
  run.confidence.resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    const auto t0 = Clock::now();
    const LocalizeResult r = next(loc, q);
    run.seconds[q] = since(t0);
    run.evaluations += r.evaluations;
    run.candidate_evaluations += r.candidate_evaluations;
    run.best[q] = {true, r.match, r.cost};
    loc.ranked(k, hyp);
    run.ranked[q] = ranked_matches(hyp);
    run.decided[q] = r.matched ? Answer{true, r.match, r.cost} : Answer{};
    run.confidence[q] = r.confidence;
  }
  run.final_path = loc.finish();
  return run;
}
}  // namespace

MethodRun run_graph(const Map& map, const DescriptorMatrix& queries, const LocalizerConfig& cfg,
                    std::size_t k) {
  check_queries(map, queries, "graph");
  Localizer loc(map, cfg);
  return run_localizer(loc, queries.rows(), k,
                       [&](Localizer& l, std::size_t q) { return l.localize(queries, q); });
}

MethodRun run_graph_matrix(const Map& map, const MatrixCosts& costs, const LocalizerConfig& cfg,
                           std::size_t k) {
  if (map.sequence_count() != 1 || map.sequence(0).size() != costs.cols())
    throw Error("graph on a cost matrix: needs a single-sequence map of " +
                std::to_string(costs.cols()) + " frames (the matrix's columns)");
  Localizer loc(costs, cfg);
  return run_localizer(loc, costs.rows(), k,
                       [](Localizer& l, std::size_t) { return l.localize_next_row(); });
}

MethodRun run_graph_matrix(const MatrixCosts& costs, const LocalizerConfig& cfg, std::size_t k) {
  if (costs.rows() == 0 || costs.cols() == 0)
    throw Error("graph on a cost matrix: the matrix is empty");
  Localizer loc(costs, cfg);
  return run_localizer(loc, costs.rows(), k,
                       [](Localizer& l, std::size_t) { return l.localize_next_row(); });
}

namespace {
// ExactSearch over `n` queries; set(q) points `costs` at query q.
template <typename Set>
MethodRun run_exact_search(const ReferenceLayout& layout, const QueryCosts& costs,
                           const LocalizerConfig& cfg, std::size_t n, std::size_t k, Set set) {
  std::vector<Hypothesis> hyp;
  ExactSearch search(layout, cfg.search, true);
  MethodRun run = start("exact", n);
  run.decides = true;
  run.decided.resize(n);
  run.confidence.resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    const auto t0 = Clock::now();
    set(q);
    const QueryAnswer a = search.step(costs);
    run.seconds[q] = since(t0);
    run.evaluations += a.evaluations;
    run.best[q] = {true, a.match, a.cost};
    search.ranked(k, hyp);
    run.ranked[q] = ranked_matches(hyp);
    run.decided[q] = a.real ? Answer{true, a.match, a.cost} : Answer{};
    run.confidence[q] = a.confidence;
  }
  run.final_path = search.final_path();
  return run;
}
}  // namespace

MethodRun run_exact(const Map& map, const DescriptorMatrix& queries, const LocalizerConfig& cfg,
                    std::size_t k) {
  check_queries(map, queries, "exact");
  const MapLayout layout(map);
  DescriptorCosts costs(sequences_of(map), cfg.float_metric);
  return run_exact_search(layout, costs, cfg, queries.rows(), k,
                          [&](std::size_t q) { costs.set_query(queries, q); });
}

MethodRun run_exact_matrix(const MatrixCosts& matrix, const LocalizerConfig& cfg, std::size_t k) {
  if (matrix.rows() == 0 || matrix.cols() == 0)
    throw Error("exact on a cost matrix: the matrix is empty");
  const PlainLayout layout({static_cast<std::uint32_t>(matrix.cols())});
  MatrixCosts costs = matrix;
  return run_exact_search(layout, costs, cfg, costs.rows(), k,
                          [&](std::size_t q) { costs.set_query(q); });
}

std::vector<Answer> scored_answers(const MethodRun& run) {
  if (run.confidence.empty()) return run.best;
  if (run.confidence.size() != run.best.size() ||
      (run.decides && run.decided.size() != run.best.size()))
    throw Error(run.name + ": confidences for " + std::to_string(run.confidence.size()) +
                " queries, answers for " + std::to_string(run.best.size()));
  std::vector<Answer> out = run.best;
  for (std::size_t q = 0; q < out.size(); ++q) {
    const double c = std::clamp(static_cast<double>(run.confidence[q]), 0.0, 1.0);
    const bool real = run.decides ? run.decided[q].present : out[q].present;
    out[q].score = real ? 1.0 - c : 1.0 + c;
  }
  return out;
}

}  // namespace seqloc
