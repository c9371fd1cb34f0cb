#pragma once
// The methods compared by `seqloc eval`, in one harness on the same descriptors of one map
// and one query drive (issue 6):
//   fi      exhaustive single image (paper 001's "FI"): the best map frame over every frame;
//   ablem   ABLE-M (paper 000): sequences of L frames, Hamming distance by diagonal sums
//           (features/sequence_distance.hpp), best sequence; binary descriptors only;
//   seqslam SeqSLAM: difference matrix, local contrast enhancement along the reference axis,
//           straight trajectories over d_s + 1 queries at velocities v_min .. v_max, scored
//           by best / second best outside a window;
//   graph   the lazy graph search of seqloc (engine Localizer, with relocalization);
//   exact   the same costs and transitions solved by dynamic programming over every frame
//           (graph/exact_search.hpp), the ceiling of the lazy search.
// Each run gives, per query, the best answer with its score (lower = better), a ranked
// list of candidates, the method's own match / no-match decision where it has one
// (graph, exact), and the time spent on that query. Threshold methods (fi, ablem,
// seqslam) answer when score <= threshold; that is their non-match cost m.
#include <cstddef>
#include <string>
#include <vector>

#include "engine/localizer_config.hpp"
#include "eval/eval_metrics.hpp"
#include "features/distance.hpp"
#include "graph/cost_sources.hpp"
#include "graph/search_types.hpp"
#include "io/descriptor_matrix.hpp"
#include "maps/map.hpp"

namespace seqloc {

struct MethodRun {
  std::string name;
  std::vector<Answer> best;                       // per query: best candidate and its score
  std::vector<std::vector<ScoredMatch>> ranked;   // per query: up to k candidates, ascending
  bool decides = false;                           // graph / exact: own real / hidden state
  std::vector<Answer> decided;                    // when decides: present = real
  std::vector<double> seconds;                    // per query
  std::size_t evaluations = 0;                    // cost evaluations, all queries ...
  std::size_t candidate_evaluations = 0;          // ... of which relocalization scans (graph)
  std::vector<PathEntry> final_path;              // graph / exact: the final best path
  // Searches (graph, exact, graph-fabmap): per query the answer's confidence in [0, 1]
  // (QueryAnswer::confidence: that the match, or the "no match", is right); empty for the
  // other methods.
  std::vector<float> confidence;
};

// The answers the PR curve and recall at 100% precision rank (lower score = better): for a
// run with confidences, every query's head with score 1 - confidence when the search's
// answer is real and 1 + confidence when it is hidden ("no match"), so the surest matches
// come first and the surest "no match" last; for the others, `best` as it is.
std::vector<Answer> scored_answers(const MethodRun& run);

// Frames of a map's sequences in map order, as FrameRefs (the column space of the methods).
std::vector<FrameRef> map_columns(const Map& map);

// FI: every query against every map frame (Hamming, or `metric` for float descriptors).
// Ties go to the lower map frame id.
MethodRun run_fi(const Map& map, const DescriptorMatrix& queries, FloatMetric metric,
                 std::size_t k = 20);

// ABLE-M with sequences of `length` frames (paper 000 uses 300 on Nordland). Sequences do
// not cross sequence boundaries; queries before the L-th have no answer.
MethodRun run_ablem(const Map& map, const DescriptorMatrix& queries, std::size_t length,
                    std::size_t k = 20);

struct SeqSlamConfig {
  int contrast_window = 10;  // R_window of the local contrast enhancement (reference frames)
  int ds = 10;               // trajectory length d_s: the trajectory covers d_s + 1 queries
  double v_min = 0.8, v_max = 1.2, v_step = 0.1;
  int match_window = 10;     // frames around the best left out of the second best
  // true (the original): the trajectory is centred on the query (needs d_s/2 later
  // queries, so it is not online); false: it ends at the query (online, causal).
  bool centred = true;
  void validate() const;  // throws naming the field
};
// The difference matrix is the per-frame cost of the descriptors in use (Hamming or
// `metric`), not SeqSLAM's own SAD of thumbnails unless the map is of thumbnails. The
// enhanced matrix is shifted by its minimum so that trajectory sums are positive and their
// ratios meaningful. The answer is the reference frame the best trajectory passes at the
// query; score = best / second best (lower = more distinctive).
MethodRun run_seqslam(const Map& map, const DescriptorMatrix& queries, const SeqSlamConfig& cfg,
                      FloatMetric metric, std::size_t k = 20);

// The Localizer on the query descriptors; the answer's score is the head's node cost (the
// PR ranks by confidence instead: scored_answers). The
// ranked list is the search's k best hypotheses after each query (the head first), scored
// by their node costs.
MethodRun run_graph(const Map& map, const DescriptorMatrix& queries, const LocalizerConfig& cfg,
                    std::size_t k = 20);
// The Localizer on a precomputed cost matrix (rows = queries, columns = the frames of a
// single-sequence map, e.g. FAB-MAP's -log p): the graph search on another method's costs.
// Throws unless the map has one sequence whose length is the matrix's column count.
MethodRun run_graph_matrix(const Map& map, const MatrixCosts& costs, const LocalizerConfig& cfg,
                           std::size_t k = 20);
// The same on a cost matrix alone, no map (`seqloc eval --matrix`): one reference sequence
// of the matrix's columns.
MethodRun run_graph_matrix(const MatrixCosts& costs, const LocalizerConfig& cfg,
                           std::size_t k = 20);
// ExactSearch with the same costs and search config; ranked: the k frames of lowest
// accumulated cost.
MethodRun run_exact(const Map& map, const DescriptorMatrix& queries, const LocalizerConfig& cfg,
                    std::size_t k = 20);
// ExactSearch on a cost matrix (one reference sequence of its columns).
MethodRun run_exact_matrix(const MatrixCosts& costs, const LocalizerConfig& cfg,
                           std::size_t k = 20);

// The enhanced SeqSLAM matrix of one sequence (rows = queries), exposed for tests.
std::vector<float> seqslam_enhance(const std::vector<float>& d, std::size_t rows,
                                   std::size_t cols, int window);

}  // namespace seqloc
