#pragma once
// Ground truth for evaluation (docs/evaluation.md, "Ground truth"): per query frame, the set
// of map frames (sequence, frame) that show the same place; an empty set means the query
// has no match in the map (off the map), so "no answer" is the right answer.
//
// Sources, each a function below:
//  - frame alignment: query k matches frame k +- T of one sequence (Nordland, T = 1);
//  - a CSV of matching sets in the Corridor format: header `query_index,matching_ref_indices`,
//    the reference indices space-separated (an empty cell = no match);
//  - positions: a map frame within R metres of the query's pose (poses from a pose CSV,
//    maps/positions.hpp);
//  - map places (multi-sequence maps): any of the above widened to every (sequence, frame)
//    of the same place (maps/topology.hpp).
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "features/frame_ref.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct GroundTruth {
  // Per query: the correct map frames, sorted ascending and unique; empty = no match exists.
  std::vector<std::vector<FrameRef>> matches;
  std::string rule;  // how it was made, for reports ("alignment +-1 frames", ...)

  std::size_t queries() const { return matches.size(); }
  bool has_match(std::size_t q) const { return q < matches.size() && !matches[q].empty(); }
  // Is `r` a correct answer for query q (false for a query beyond the truth).
  bool correct(std::size_t q, FrameRef r) const;
  std::size_t queries_with_match() const;
};

// Query k matches frames k - T .. k + T of `sequence` (clipped to [0, sequence_length)).
// A query whose own aligned frame k lies beyond the sequence (k >= sequence_length: a map
// built from the first part of the drive) shows a place the map does not hold and gets an
// empty set (off the map), even where the tolerance would reach the sequence's last frames.
GroundTruth truth_by_alignment(std::size_t queries, std::uint32_t sequence,
                               std::uint32_t sequence_length, std::uint32_t tolerance);

// The Corridor format. References index frames of `sequence` (length `sequence_length`;
// an index beyond it is an error naming the file and line). Queries not listed up to
// `queries` (0 = as many as the file's largest index + 1) have no match.
GroundTruth truth_from_csv(const std::string& path, std::uint32_t sequence,
                           std::uint32_t sequence_length, std::size_t queries = 0);

// Query poses from a pose CSV (frame column = query index, else row order); queries the
// file does not cover have an unknown position. Throws when the file is not metric x/y
// while the map is (the two frames could not be compared) - lat/lon is projected about
// the map's origin when the map's positions are LatLon.
std::vector<Position> read_query_positions(const std::string& path, const Map& map,
                                           std::size_t queries);

// The rows of such a pose CSV as (query index, position in the map's frame), ascending by
// query, unknown positions left out; the same checks and projection as read_query_positions,
// for a stream whose length is not known ahead (memory grows with the file's rows, not with
// its largest frame number).
std::vector<std::pair<std::size_t, Position>> read_query_position_rows(const std::string& path,
                                                                       const Map& map);

// Every map frame (any sequence) within `radius` metres of the query's position. A query
// of unknown position gets an empty set (no match). Throws when the map has no positions.
GroundTruth truth_by_positions(const std::vector<Position>& query_positions, const Map& map,
                               double radius);
// One query's set of truth_by_positions (empty for an unknown position), ascending.
std::vector<FrameRef> frames_within(const Map& map, const Position& at, double radius);

// Ground truth by positions for an online stream of unknown length (`seqloc localize
// --truth-poses`): query q's set is the one truth_by_positions gives it, made when asked.
class StreamPositionTruth {
 public:
  // Reads the pose CSV (read_query_position_rows); throws as truth_by_positions does.
  StreamPositionTruth(const std::string& path, const Map& map, double radius);
  // GroundTruth semantics: a real answer inside the set, or no answer where the set is
  // empty (a query the file has no known position for included).
  bool correct(std::size_t q, bool matched, FrameRef answer) const;

 private:
  const Map& map_;
  double radius_;
  std::vector<std::pair<std::size_t, Position>> rows_;
};

// Widens every set to the places of its frames: all (sequence, frame) of the same place.
GroundTruth widen_by_places(const GroundTruth& truth, const Map& map);

// The ground truth a user names on the command line (`--gt` and its options of `seqloc
// eval` and `seqloc calibrate`): "align" / "align:T", "names" (query positions from image
// names "@<utm_east>@<utm_north>@...", the VPR-methods-evaluation convention; needs
// `query_images`), a matching-set CSV (recognised by its header), or any other CSV as query
// poses. Positions match map frames within `radius` metres.
struct TruthSpec {
  std::string source = "align:1";
  std::string sequence;  // map sequence of align / CSV indices; empty = the first
  double radius = 25.0;  // metres, for poses
  bool places = false;   // widen to map places
};
GroundTruth load_ground_truth(const TruthSpec& spec, const Map& map, std::size_t queries,
                              const std::vector<std::string>& query_images = {});

}  // namespace seqloc
