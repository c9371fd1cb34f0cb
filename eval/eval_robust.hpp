#pragma once
// Robustness of the searches (issue 11, part 4): query streams derived from one recorded
// drive - played at another speed, or with a stretch replaced by frames the map does not
// hold - with their ground truth carried along, and the numbers of one robustness row per
// (stream, method): online accuracy, off-map queries answered "no match", on-map queries
// right, queries to recover after a return to the map, PR AUC and recall at 100% precision.
// docs/evaluation.md gives the definitions. Plain computations: no I/O; bad input throws
// seqloc::Error naming the option.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "eval/eval_baselines.hpp"
#include "eval/eval_metrics.hpp"
#include "eval/eval_truth.hpp"
#include "io/descriptor_matrix.hpp"

#include <nlohmann/json_fwd.hpp>
#include "graph/cost_sources.hpp"

namespace seqloc {

// ---- derived streams ---------------------------------------------------------------------
// Query k of a derived stream: a frame of the original drive, or (detour) a frame of the
// detour source, which the map does not hold.
struct StreamPick {
  bool detour = false;
  std::size_t index = 0;  // row of the drive, or of the detour source
  bool operator==(const StreamPick& o) const { return detour == o.detour && index == o.index; }
};
struct DerivedStream {
  std::string name;  // "speed 2", "detour 700:900"
  std::vector<StreamPick> picks;
  std::size_t size() const { return picks.size(); }
};

// "0.5,1.5,2,3": each a number in 0.01 .. 1000. Throws naming `option`.
std::vector<double> parse_speeds(const std::string& text, const std::string& option = "--speeds");

// Speed s: query k is original frame floor(k * s) for k = 0, 1, ... while that frame lies
// inside the drive of `queries` frames (s = 0.5 repeats every frame twice, 2 keeps every
// second). floor is taken with a tolerance of 1e-9 so that decimal speeds (0.1, 0.29) give
// the frames their decimal products name. Throws unless 0.01 <= s <= 1000 and queries > 0.
DerivedStream speed_stream(std::size_t queries, double speed);

// A detour: queries [first, end) (0-based, half-open, as a Python slice) of the drive are
// replaced by detour frames 0, 1, ..., end - first - 1.
struct DetourSpec {
  std::size_t first = 0, end = 0;
  std::size_t length() const { return end - first; }
};
// "A:B" with 0 <= A < B. Throws naming `option`.
DetourSpec parse_detour(const std::string& text, const std::string& option = "--detour");
// "A:B,C:D,...": one detour each (each its own stream). Throws naming `option`.
std::vector<DetourSpec> parse_detours(const std::string& text,
                                      const std::string& option = "--detour");
// Throws when B exceeds the drive's `queries` or the detour source has fewer frames than
// B - A (naming --detour / --detour-images).
DerivedStream detour_stream(std::size_t queries, const DetourSpec& detour,
                            std::size_t detour_frames);

// The truth of a derived stream: query k has the truth of the drive's frame it shows; a
// detour frame has none (off the map). Throws when a pick lies beyond the truth.
GroundTruth derive_truth(const GroundTruth& truth, const DerivedStream& stream);
// The stream's descriptors: rows of `drive` and, for detour picks, of `detour` (which must
// then be given, of the same kind and size as the drive's).
DescriptorMatrix derive_queries(const DescriptorMatrix& drive, const DescriptorMatrix* detour,
                                const DerivedStream& stream);
// The same for a cost matrix (rows = queries): rows of `drive` and of `detour` (same
// column count).
MatrixCosts derive_matrix(const MatrixCosts& drive, const MatrixCosts* detour,
                          const DerivedStream& stream);

// ---- robustness metrics -------------------------------------------------------------------
// Queries to recover: for each return to the map (a query with truth whose predecessor has
// none; the drive's first query is not a return), the number of queries from that first
// on-map query until the first right answer (a real answer inside the truth): 0 = the first
// on-map query is answered right. A return whose on-map stretch (up to the next query
// without truth, or the end) has no right answer is unrecovered; it counts the stretch's
// length, a lower bound.
struct Recovery {
  std::size_t returns = 0;
  std::size_t unrecovered = 0;
  std::vector<std::size_t> counts;                         // one per return, in stream order
  double mean = std::numeric_limits<double>::quiet_NaN();  // NaN without returns
  std::size_t max = 0;
};
// `decided`: per query the method's own answer (present = real, "no match" otherwise).
Recovery recovery_counts(const GroundTruth& truth, const std::vector<Answer>& decided);

// ---- a reference for the return --------------------------------------------------------
// How soon a plain sequence detector tells the place after a return, at the method's own
// false-alarm rate off the map: the yardstick of "queries to recover" (a return the
// query's costs themselves cannot tell sooner is not the search's fault). Each query's raw
// costs against the map's frames become z-scores over the row; the detector with window k
// sums them along the speed-1 sequences of its last k queries and answers the frame where
// the lowest sum ends, when that sum is lower than the lowest one ending more than
// `distinct` frames away by at least a threshold. Over windows 1 .. `windows` and every
// threshold, the reference is the smallest mean delay over the stream's returns (counted as
// recovery_counts counts) of a detector that fires at no more than the given share of the
// off-map queries. The window and threshold are chosen knowing the truth: a detector tuned
// in hindsight, a lower yardstick than any online rule with the same false alarms at that
// speed, not a bound for every method (one that knows where the drive left the map, or its
// speed changes, may do better).
struct SequenceDetectorTable {
  std::size_t queries = 0, windows = 0;
  // [q * windows + (k - 1)]: the best sum's end frame and the gap to the best distinct one
  // (+inf when no distinct frame, NaN when the window does not fit: k > q + 1 or k > frames).
  std::vector<std::uint32_t> best;
  std::vector<float> gap;
};
// `row_of(q, out)` writes query q's raw costs against the `frames` frames (lower = better).
// Throws on a non-finite cost (naming the query) or when windows or frames are 0.
SequenceDetectorTable sequence_detector_table(
    std::size_t queries, std::size_t frames, const std::function<void(std::size_t, float*)>& row_of,
    std::size_t windows, std::size_t distinct);
struct DetectorReference {
  double recover_mean = std::numeric_limits<double>::quiet_NaN();  // NaN: no return
  std::size_t window = 0;
  double threshold = std::numeric_limits<double>::quiet_NaN();
  double false_alarms = std::numeric_limits<double>::quiet_NaN();  // its off-map share
};
// The reference for `truth` (frames of the map's sequence `sequence`) at a false-alarm
// budget in [0, 1]. Throws when the table's query count is not the truth's.
DetectorReference detector_reference(const SequenceDetectorTable& table, const GroundTruth& truth,
                                     double false_alarm_budget, std::uint32_t sequence = 0);

struct RobustnessRow {
  std::string stream, method;
  std::size_t queries = 0, off_map = 0, on_map = 0;  // off map = no truth
  double accuracy = 0;  // paper 001's (0.5 rule) of the method's own decisions
  // Shares; NaN when the stream has no such query.
  double off_map_no_match = std::numeric_limits<double>::quiet_NaN();
  double on_map_right = std::numeric_limits<double>::quiet_NaN();
  Recovery recovery;
  double pr_auc = 0, recall_at_full_precision = 0;  // PR of scored_answers(run)
  double configured_m = 0;
  // Hidden answers among the detour's own queries (the frames --detour-images put in),
  // whatever else of the stream is off the map (a map built from part of the drive); NaN
  // for a stream without a detour.
  double detour_no_match = std::numeric_limits<double>::quiet_NaN();
  // The sequence detector's queries to recover at this row's off-map false alarms
  // (1 - off_map_no_match); NaN when not measured (no return, or a map of several sequences).
  DetectorReference reference;
};
// The row of one run of a method that decides (graph, exact); `derived`, when given, is the
// stream the run answered (for detour_no_match). Throws when the run does not decide or its
// answers do not match the truth's query count.
RobustnessRow robustness_row(const std::string& stream, const GroundTruth& truth,
                             const MethodRun& run, double configured_m,
                             const DerivedStream* derived = nullptr);

// robustness.csv: header
//   stream,method,queries,off_map,on_map,accuracy,off_map_no_match,on_map_right,returns,
//   unrecovered,recover_mean,recover_max,pr_auc,recall_at_100_precision,detour_no_match,
//   reference_recover,reference_window
// (empty cells where a share, the recovery or the reference is undefined).
std::string robustness_csv(const std::vector<RobustnessRow>& rows);
// A JSON array of objects with the same keys (null where undefined).
nlohmann::ordered_json robustness_json(const std::vector<RobustnessRow>& rows);
// A Markdown section "## Robustness" with the table and the definitions in short.
std::string robustness_markdown(const std::vector<RobustnessRow>& rows);

}  // namespace seqloc
