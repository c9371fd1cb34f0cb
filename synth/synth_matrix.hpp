#pragma once
// Synthetic similarity matrices with speed changes and detours (issue 11's synthetic target),
// for `seqloc synth matrix`: rows = queries, columns = reference frames, higher = more alike.
//
// Model. Every cell is background N(background_mean, background_sigma). A query on the path
// sits at a real-valued reference position p; its cell round(p) is N(path_mean, path_sigma)
// and the cells round(p) +- 1 are N(neighbour_mean, neighbour_sigma). The path starts at
// start_reference and moves by the current speed each query; the speed is drawn
// U(speed_min, speed_max) for segments of U{segment_min .. segment_max} queries. Queries
// [detour_start, detour_start + detour_length) are off the map (background only); the path
// then resumes at resume_reference (negative: where it left) with a new speed segment. A
// position beyond the last reference is off the map too (the drive left the map's end).
//
// Ground truth: the true reference of an on-map query is round(p), matched with a tolerance
// of +-1 (clipped to the matrix); off-map queries have none.
//
// Deterministic: the same options give the same bytes (own splitmix64 generator and
// Box-Muller draws, no std:: distributions); the path and the values draw from separate
// streams of the seed.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace seqloc {

struct SynthMatrixOptions {
  std::size_t queries = 2000, references = 10000;
  std::uint64_t seed = 1;
  double background_mean = 0.3, background_sigma = 0.05;
  double path_mean = 0.8, path_sigma = 0.03;
  double neighbour_mean = 0.55, neighbour_sigma = 0.05;
  double speed_min = 0.8, speed_max = 1.2;          // reference frames per query
  std::size_t segment_min = 50, segment_max = 150;  // queries per speed segment
  double start_reference = 500;
  std::size_t detour_start = 800, detour_length = 200;  // length 0: no detour
  double resume_reference = 6000;  // where the path resumes after the detour; < 0: where it left
  // Throws seqloc::Error naming the field and the problem.
  void validate() const;
};

enum class SynthMatrixSegmentKind { Path, Detour, BeyondMap };
std::string to_string(SynthMatrixSegmentKind kind);  // "path", "detour", "beyond_map"

// A run of queries of one kind (a path segment has one speed).
struct SynthMatrixSegment {
  std::size_t first_query = 0, queries = 0;
  SynthMatrixSegmentKind kind = SynthMatrixSegmentKind::Path;
  double speed = 0;           // path: frames per query; 0 otherwise
  double start_position = 0;  // path: position of its first query; NaN otherwise
};

struct SynthMatrix {
  std::size_t rows = 0, cols = 0;
  std::vector<float> values;                 // rows * cols similarities, row-major
  std::vector<double> position;              // per query; NaN off the map
  std::vector<SynthMatrixSegment> segments;  // in query order, covering every query
  bool on_map(std::size_t q) const;
  // round(position), for an on-map query.
  std::size_t true_reference(std::size_t q) const;
  // Per query: the references within `tolerance` of the true one, ascending; empty off map.
  std::vector<std::vector<std::size_t>> truth(std::size_t tolerance = 1) const;
};

SynthMatrix make_synth_matrix(const SynthMatrixOptions& options);

// Files written by write_synth_matrix (each atomically):
//   OUT/similarity.npy   float32 [queries, references]
//   OUT/truth.csv        `query_index,matching_ref_indices` (space-separated, +-1; empty
//                        cell = no match), the matching-set format `seqloc eval --gt` reads
//   OUT/positions.csv    `query,position,true_reference,on_map`
//   OUT/segments.csv     `first_query,queries,kind,speed,start_position`
//   OUT/synth_matrix.json  the options
struct SynthMatrixFiles {
  std::string similarity, truth, positions, segments, manifest;
};
SynthMatrixFiles write_synth_matrix(const std::string& out_dir, const SynthMatrix& matrix,
                                    const SynthMatrixOptions& options);

}  // namespace seqloc
