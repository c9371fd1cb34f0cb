#include "synth/synth_matrix.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"
#include "io/splitmix.hpp"

namespace seqloc {

namespace {

// splitmix64: a small, well-mixed generator whose sequence is fixed by its definition.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() { return splitmix64(s_); }
  // [0, 1) with 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  // N(0, 1) by Box-Muller, both values of a pair used.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 6.283185307179586 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  std::uint64_t s_;
  double spare_ = 0;
  bool has_spare_ = false;
};

void check(bool ok, const std::string& what) {
  if (!ok) throw Error("synth matrix: " + what);
}

std::string num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

}  // namespace

void SynthMatrixOptions::validate() const {
  check(queries > 0, "queries must be > 0");
  check(references >= 3, "references must be >= 3");
  check(queries <= 1000000 && references <= 1000000 && queries * references <= 500000000ULL,
        "queries x references must be at most 5e8 cells (" + std::to_string(queries) + " x " +
            std::to_string(references) + ")");
  for (const auto& [name, v] : {std::pair<const char*, double>{"background_mean", background_mean},
                                {"path_mean", path_mean},
                                {"neighbour_mean", neighbour_mean}})
    check(std::isfinite(v), std::string(name) + " must be a finite number");
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"background_sigma", background_sigma},
        {"path_sigma", path_sigma},
        {"neighbour_sigma", neighbour_sigma}})
    check(std::isfinite(v) && v >= 0, std::string(name) + " must be >= 0");
  check(std::isfinite(speed_min) && std::isfinite(speed_max) && speed_min > 0 &&
            speed_min <= speed_max,
        "speeds " + num(speed_min) + ".." + num(speed_max) + ": need 0 < min <= max");
  check(segment_min >= 1 && segment_min <= segment_max,
        "segment lengths " + std::to_string(segment_min) + ".." + std::to_string(segment_max) +
            ": need 1 <= min <= max");
  check(std::isfinite(start_reference) && start_reference >= 0 &&
            start_reference <= static_cast<double>(references) - 1,
        "start reference " + num(start_reference) + " must lie in 0.." +
            std::to_string(references - 1));
  check(detour_length == 0 || detour_start + detour_length <= queries,
        "detour of queries " + std::to_string(detour_start) + ".." +
            std::to_string(detour_start + detour_length - 1) + " reaches beyond the " +
            std::to_string(queries) + " queries");
  check(std::isfinite(resume_reference) && resume_reference <= static_cast<double>(references) - 1,
        "resume reference " + num(resume_reference) + " must be < " + std::to_string(references) +
            " (negative: where the path left)");
}

std::string to_string(SynthMatrixSegmentKind k) {
  switch (k) {
    case SynthMatrixSegmentKind::Path:
      return "path";
    case SynthMatrixSegmentKind::Detour:
      return "detour";
    case SynthMatrixSegmentKind::BeyondMap:
      return "beyond_map";
  }
  return "?";
}

bool SynthMatrix::on_map(std::size_t q) const {
  return q < position.size() && !std::isnan(position[q]);
}

std::size_t SynthMatrix::true_reference(std::size_t q) const {
  if (!on_map(q)) throw Error("synth matrix: query " + std::to_string(q) + " is off the map");
  return static_cast<std::size_t>(std::llround(position[q]));
}

std::vector<std::vector<std::size_t>> SynthMatrix::truth(std::size_t tolerance) const {
  std::vector<std::vector<std::size_t>> t(rows);
  for (std::size_t q = 0; q < rows; ++q) {
    if (!on_map(q)) continue;
    const std::size_t j = true_reference(q);
    const std::size_t lo = j >= tolerance ? j - tolerance : 0;
    const std::size_t hi = std::min(cols - 1, j + tolerance);
    for (std::size_t i = lo; i <= hi; ++i) t[q].push_back(i);
  }
  return t;
}

SynthMatrix make_synth_matrix(const SynthMatrixOptions& o) {
  o.validate();
  SynthMatrix m;
  m.rows = o.queries;
  m.cols = o.references;
  m.position.assign(o.queries, std::numeric_limits<double>::quiet_NaN());
  const double last = static_cast<double>(o.references) - 1;
  const double nan = std::numeric_limits<double>::quiet_NaN();

  // The path: positions and segments.
  Rng path_rng(o.seed * 0x2545F4914F6CDD1DULL + 1);
  const std::size_t detour_end = o.detour_start + o.detour_length;
  double p = o.start_reference, speed = 0;
  std::size_t left_in_segment = 0;  // 0: draw a new speed segment at the next path query
  bool after_detour = false;
  auto open = [&](std::size_t q, SynthMatrixSegmentKind kind, double sp, double start) {
    m.segments.push_back({q, 0, kind, sp, start});
  };
  for (std::size_t q = 0; q < o.queries; ++q) {
    const bool detour = o.detour_length > 0 && q >= o.detour_start && q < detour_end;
    if (detour) {
      if (m.segments.empty() || m.segments.back().kind != SynthMatrixSegmentKind::Detour)
        open(q, SynthMatrixSegmentKind::Detour, 0, nan);
      left_in_segment = 0;
      after_detour = true;
    } else {
      if (after_detour) {
        if (o.resume_reference >= 0) p = o.resume_reference;
        after_detour = false;
      } else if (q > 0) {
        p += speed;
      }
      if (p > last + 0.5 - 1e-9) {  // round(p) beyond the last reference
        if (m.segments.empty() || m.segments.back().kind != SynthMatrixSegmentKind::BeyondMap)
          open(q, SynthMatrixSegmentKind::BeyondMap, 0, nan);
      } else {
        if (left_in_segment == 0 || m.segments.back().kind != SynthMatrixSegmentKind::Path) {
          speed = o.speed_min + (o.speed_max - o.speed_min) * path_rng.uniform();
          left_in_segment =
              o.segment_min +
              static_cast<std::size_t>(path_rng.uniform() *
                                       static_cast<double>(o.segment_max - o.segment_min + 1));
          open(q, SynthMatrixSegmentKind::Path, speed, p);
        }
        --left_in_segment;
        m.position[q] = p;
      }
    }
    ++m.segments.back().queries;
  }

  // The values, row by row from their own stream.
  Rng value_rng(o.seed * 0x9E3779B97F4A7C15ULL + 7);
  m.values.resize(o.queries * o.references);
  for (std::size_t q = 0; q < o.queries; ++q) {
    float* row = m.values.data() + q * o.references;
    for (std::size_t j = 0; j < o.references; ++j)
      row[j] = static_cast<float>(o.background_mean + o.background_sigma * value_rng.normal());
    if (!m.on_map(q)) continue;
    const std::size_t j = m.true_reference(q);
    row[j] = static_cast<float>(o.path_mean + o.path_sigma * value_rng.normal());
    if (j > 0)
      row[j - 1] = static_cast<float>(o.neighbour_mean + o.neighbour_sigma * value_rng.normal());
    if (j + 1 < o.references)
      row[j + 1] = static_cast<float>(o.neighbour_mean + o.neighbour_sigma * value_rng.normal());
  }
  return m;
}

SynthMatrixFiles write_synth_matrix(const std::string& out_dir, const SynthMatrix& m,
                                    const SynthMatrixOptions& o) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw make_error(out_dir, "cannot create the folder: " + ec.message());
  SynthMatrixFiles f;
  const std::string d = out_dir + "/";
  f.similarity = d + "similarity.npy";
  f.truth = d + "truth.csv";
  f.positions = d + "positions.csv";
  f.segments = d + "segments.csv";
  f.manifest = d + "synth_matrix.json";
  write_npy_matrix(f.similarity, m.values.data(), m.rows, m.cols);

  std::ostringstream t;
  t << "query_index,matching_ref_indices\n";
  const auto truth = m.truth(1);
  for (std::size_t q = 0; q < m.rows; ++q) {
    t << q << ",";
    for (std::size_t i = 0; i < truth[q].size(); ++i) t << (i ? " " : "") << truth[q][i];
    t << "\n";
  }
  write_file_atomically(f.truth, t.str());

  std::ostringstream p;
  p << "query,position,true_reference,on_map\n";
  for (std::size_t q = 0; q < m.rows; ++q) {
    if (m.on_map(q))
      p << q << "," << num(m.position[q]) << "," << m.true_reference(q) << ",1\n";
    else
      p << q << ",,,0\n";
  }
  write_file_atomically(f.positions, p.str());

  std::ostringstream s;
  s << "first_query,queries,kind,speed,start_position\n";
  for (const SynthMatrixSegment& g : m.segments) {
    s << g.first_query << "," << g.queries << "," << to_string(g.kind) << ",";
    if (g.kind == SynthMatrixSegmentKind::Path)
      s << num(g.speed) << "," << num(g.start_position);
    else
      s << ",";
    s << "\n";
  }
  write_file_atomically(f.segments, s.str());

  nlohmann::ordered_json segments = nlohmann::ordered_json::array();
  for (const SynthMatrixSegment& g : m.segments)
    segments.push_back({{"first_query", g.first_query},
                        {"queries", g.queries},
                        {"kind", to_string(g.kind)},
                        {"speed", g.speed},
                        {"start_position", g.start_position}});
  const nlohmann::ordered_json j = {
      {"queries", o.queries},
      {"references", o.references},
      {"seed", o.seed},
      {"values", "similarity (higher = more alike), float32, rows = queries"},
      {"background", {o.background_mean, o.background_sigma}},
      {"path", {o.path_mean, o.path_sigma}},
      {"neighbours", {o.neighbour_mean, o.neighbour_sigma}},
      {"speeds", {o.speed_min, o.speed_max}},
      {"segment_queries", {o.segment_min, o.segment_max}},
      {"start_reference", o.start_reference},
      {"detour", {{"start", o.detour_start}, {"length", o.detour_length}}},
      {"resume_reference", o.resume_reference},
      {"truth", "true reference round(position), tolerance +-1; off the map: none"},
      {"segments", segments}};
  write_file_atomically(f.manifest, j.dump(2) + "\n");
  return f;
}

}  // namespace seqloc
