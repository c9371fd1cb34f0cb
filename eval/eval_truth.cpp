#include "eval/eval_truth.hpp"

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "io/csv.hpp"
#include "io/error.hpp"
#include "io/file_input.hpp"
#include "maps/positions.hpp"
#include "maps/topology.hpp"

namespace seqloc {

bool GroundTruth::correct(std::size_t q, FrameRef r) const {
  if (q >= matches.size()) return false;
  return std::binary_search(matches[q].begin(), matches[q].end(), r);
}

std::size_t GroundTruth::queries_with_match() const {
  std::size_t n = 0;
  for (const auto& m : matches) n += !m.empty();
  return n;
}

GroundTruth truth_by_alignment(std::size_t queries, std::uint32_t sequence,
                               std::uint32_t sequence_length, std::uint32_t tolerance) {
  GroundTruth gt;
  gt.rule = "frame alignment: query k matches frames k-" + std::to_string(tolerance) + " .. k+" +
            std::to_string(tolerance) + " of sequence " + std::to_string(sequence);
  if (queries > sequence_length)
    gt.rule += "; queries " + std::to_string(sequence_length) + " .. " +
               std::to_string(queries - 1) + " lie beyond its " + std::to_string(sequence_length) +
               " frames (off the map)";
  gt.matches.resize(queries);
  for (std::size_t k = 0; k < queries && k < sequence_length; ++k) {
    const std::size_t lo = k >= tolerance ? k - tolerance : 0;
    const std::size_t hi = std::min<std::size_t>(k + tolerance, std::size_t{sequence_length} - 1);
    if (sequence_length == 0) continue;
    for (std::size_t j = lo; j <= hi; ++j)
      gt.matches[k].push_back({sequence, static_cast<std::uint32_t>(j)});
  }
  return gt;
}

namespace {
std::size_t parse_index(const std::string& text, const std::string& where) {
  std::size_t pos = 0;
  unsigned long long v = 0;
  try {
    v = std::stoull(text, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (pos != text.size() || text.empty() || text[0] == '-')
    throw make_error(where, "'" + text + "' is not a frame index (a non-negative integer)");
  return static_cast<std::size_t>(v);
}

void sort_unique(std::vector<FrameRef>& v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
}
}  // namespace

GroundTruth truth_from_csv(const std::string& path, std::uint32_t sequence,
                           std::uint32_t sequence_length, std::size_t queries) {
  CsvReader csv(path);  // regular files only; "<path>: cannot open the file"
  std::vector<std::string_view> f;
  if (!csv.next(f)) throw make_error(path, "empty file (expected a header)");
  if (join_fields(f) != "query_index,matching_ref_indices")
    throw make_error(csv.where(),
                     "header must be 'query_index,matching_ref_indices', got '" + join_fields(f) + "'");
  GroundTruth gt;
  gt.rule = "matching sets from " + path;
  std::vector<bool> seen;
  while (csv.next(f)) {
    const std::string where = csv.where();
    if (f.size() != 2) throw make_error(where, "expected 'query_index,matching_ref_indices'");
    const std::size_t q = parse_index(std::string(f[0]), where + ": query_index");
    if (queries != 0 && q >= queries)
      throw make_error(where, "query_index " + std::to_string(q) + " beyond the " +
                                  std::to_string(queries) + " queries");
    // Without a query count the largest index sizes the table: bounded before allocating.
    constexpr std::size_t kMaxQueries = 10'000'000;
    if (queries == 0 && q >= kMaxQueries)
      throw make_error(where, "query_index " + std::to_string(q) + " is over the limit of " +
                                  std::to_string(kMaxQueries) + " queries");
    if (gt.matches.size() <= q) {
      gt.matches.resize(q + 1);
      seen.resize(q + 1, false);
    }
    if (seen[q]) throw make_error(where, "query_index " + std::to_string(q) + " listed twice");
    seen[q] = true;
    std::istringstream refs{std::string(f[1])};
    std::string tok;
    while (refs >> tok) {
      const std::size_t r = parse_index(tok, where + ": matching_ref_indices");
      if (r >= sequence_length)
        throw make_error(where, "reference index " + std::to_string(r) + " beyond the " +
                                    std::to_string(sequence_length) + " reference frames");
      gt.matches[q].push_back({sequence, static_cast<std::uint32_t>(r)});
    }
    sort_unique(gt.matches[q]);
  }
  if (queries != 0) gt.matches.resize(queries);
  return gt;
}

std::vector<std::pair<std::size_t, Position>> read_query_position_rows(const std::string& path,
                                                                       const Map& map) {
  const PoseTable table = read_pose_table(path);
  const PositionFrame& frame = map.position_frame();
  if (frame.kind == PositionKind::None) throw make_error(path, "the map has no positions");
  if (table.kind != frame.kind)
    throw make_error(path, "poses are " + to_string(table.kind) + " but the map's positions are " +
                               to_string(frame.kind));
  std::optional<LocalProjection> proj;
  if (frame.kind == PositionKind::LatLon) proj.emplace(frame.origin_lat, frame.origin_lon);
  std::vector<std::pair<std::size_t, Position>> rows;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const PoseRow& r = table.rows[i];
    rows.emplace_back(table.has_frame ? r.frame : i,
                      proj && r.value.known() ? proj->to_local(r.value.x, r.value.y) : r.value);
  }
  // read_pose_table refuses a frame listed twice.
  std::sort(rows.begin(), rows.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::pair<std::size_t, Position>> out;
  for (const auto& r : rows)
    if (r.second.known()) out.push_back(r);
  return out;
}

std::vector<Position> read_query_positions(const std::string& path, const Map& map,
                                           std::size_t queries) {
  std::vector<Position> out(queries);
  for (const auto& [q, p] : read_query_position_rows(path, map))
    if (q < queries) out[q] = p;
  return out;
}

namespace {
void check_position_truth(const Map& map, double radius) {
  if (!(radius > 0) || !std::isfinite(radius))
    throw Error("ground truth: radius must be a positive number of metres");
  bool any = false;
  for (const auto& s : map.sequences()) any = any || s.known_positions() > 0;
  if (!any) throw Error("ground truth by positions: the map's sequences have no positions");
}
}  // namespace

std::vector<FrameRef> frames_within(const Map& map, const Position& at, double radius) {
  std::vector<FrameRef> out;
  if (!at.known()) return out;
  for (std::size_t t = 0; t < map.sequence_count(); ++t) {
    const Sequence& s = map.sequence(t);
    for (std::size_t j = 0; j < s.size(); ++j) {
      const Position r = s.position(j);
      if (r.known() && std::hypot(r.x - at.x, r.y - at.y) <= radius)
        out.push_back({static_cast<std::uint32_t>(t), static_cast<std::uint32_t>(j)});
    }
  }
  return out;
}

GroundTruth truth_by_positions(const std::vector<Position>& query_positions, const Map& map,
                               double radius) {
  check_position_truth(map, radius);
  GroundTruth gt;
  std::ostringstream rule;
  rule << "positions: map frames within " << radius << " m of the query";
  gt.rule = rule.str();
  gt.matches.resize(query_positions.size());
  for (std::size_t q = 0; q < query_positions.size(); ++q)
    gt.matches[q] = frames_within(map, query_positions[q], radius);
  return gt;
}

StreamPositionTruth::StreamPositionTruth(const std::string& path, const Map& map, double radius)
    : map_(map), radius_(radius) {
  check_position_truth(map, radius);
  rows_ = read_query_position_rows(path, map);
}

bool StreamPositionTruth::correct(std::size_t q, bool matched, FrameRef answer) const {
  const auto it = std::lower_bound(rows_.begin(), rows_.end(), q,
                                   [](const auto& e, std::size_t k) { return e.first < k; });
  const std::vector<FrameRef> set =
      it != rows_.end() && it->first == q ? frames_within(map_, it->second, radius_)
                                          : std::vector<FrameRef>{};
  if (set.empty()) return !matched;
  return matched && std::binary_search(set.begin(), set.end(), answer);
}

GroundTruth widen_by_places(const GroundTruth& truth, const Map& map) {
  const MapTopology topo(map);
  GroundTruth gt;
  gt.rule = truth.rule + ", widened to map places";
  gt.matches.resize(truth.matches.size());
  for (std::size_t q = 0; q < truth.matches.size(); ++q) {
    for (const FrameRef& r : truth.matches[q]) {
      if (r.sequence >= map.sequence_count() || r.frame >= map.sequence(r.sequence).size())
        throw make_error("ground truth", "query " + std::to_string(q) + ": frame (" +
                                             std::to_string(r.sequence) + ", " +
                                             std::to_string(r.frame) + ") is not in the map");
      for (FrameId id : topo.place(topo.place_of(map.id(r)))) gt.matches[q].push_back(map.ref(id));
    }
    sort_unique(gt.matches[q]);
  }
  return gt;
}

GroundTruth load_ground_truth(const TruthSpec& a, const Map& map, std::size_t queries,
                              const std::vector<std::string>& query_images) {
  std::uint32_t seq = 0;
  if (!a.sequence.empty()) {
    const auto s = map.find_sequence(a.sequence);
    if (!s) throw make_error("--gt-sequence", "no sequence '" + a.sequence + "' in the map");
    seq = static_cast<std::uint32_t>(*s);
  }
  if (map.sequence_count() == 0) throw make_error("--gt", "the map has no sequences");
  const auto len = static_cast<std::uint32_t>(map.sequence(seq).size());
  GroundTruth gt;
  if (a.source == "align" || a.source.rfind("align:", 0) == 0) {
    long t = 1;
    if (a.source.size() > 6) {
      char* end = nullptr;
      t = std::strtol(a.source.c_str() + 6, &end, 10);
      if (*end != '\0' || t < 0) throw make_error("--gt", "align:T needs a frame count T >= 0");
    }
    gt = truth_by_alignment(queries, seq, len, static_cast<std::uint32_t>(t));
  } else if (a.source == "names") {
    if (query_images.size() != queries)
      throw make_error("--gt names",
                       "needs the query drive as images whose names carry "
                       "their positions (not descriptors)");
    std::vector<Position> pos(queries);
    for (std::size_t q = 0; q < queries; ++q) {
      const auto p = utm_from_file_name(query_images[q]);
      if (!p)
        throw make_error(query_images[q],
                         "the name does not start with @<utm_east>@<utm_north>@ "
                         "(needed by --gt names)");
      pos[q] = *p;
    }
    if (map.position_frame().kind != PositionKind::Metric)
      throw make_error("--gt names",
                       "the map's positions are not metric x/y (UTM), so UTM query "
                       "positions cannot be compared with them");
    gt = truth_by_positions(pos, map, a.radius);
    gt.rule = "positions from query image names (@utm): " + gt.rule;
  } else {
    if (std::filesystem::exists(a.source)) require_regular_file(a.source);
    std::ifstream in(a.source);
    if (!in) throw make_error(a.source, "cannot open ground truth (or give align:T)");
    std::string header;
    std::getline(in, header);
    if (header.rfind("query_index,matching_ref_indices", 0) == 0)
      gt = truth_from_csv(a.source, seq, len, queries);
    else
      gt = truth_by_positions(read_query_positions(a.source, map, queries), map, a.radius);
  }
  if (a.places) gt = widen_by_places(gt, map);
  return gt;
}

}  // namespace seqloc
