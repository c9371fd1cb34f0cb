#pragma once
// The picture of an online run (`seqloc localize --picture`): sequence 0's cost matrix
// (dark = alike, each row stretched to its own range), the nodes the search explored (blue)
// and the final path (red; orange = hidden), drawn as the run goes into a canvas of at most
// kRows x kCols pixels. Columns are map frames sampled down to kCols; rows are queries, and
// when the stream outgrows kRows rows, pairs of rows are merged (path over explored over
// costs; the cost shading of the first), so the picture - and its memory - stays bounded
// for any stream length. A stream of at most kRows queries has one row per query.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "graph/search_types.hpp"

namespace seqloc {

class QueryCosts;

class RunPicture {
 public:
  static constexpr std::size_t kRows = 2000, kCols = 1000;
  // `columns`: sequence 0's length.
  explicit RunPicture(std::size_t columns);

  // Query `query` (0-based stream index, in order): its costs and explored frames.
  void add_query(std::size_t query, const QueryCosts& costs, const std::vector<FrameRef>& explored);
  void add_path(const PathEntry& e);  // query = stream index
  // Writes the PNG (the format checked by check_picture_path); throws naming `path`.
  void write(const std::string& path) const;

  std::size_t queries() const { return queries_; }
  std::size_t queries_per_row() const { return stride_; }

 private:
  std::size_t row_of(std::size_t query) const { return query / stride_; }
  void halve();

  std::size_t columns_, width_;
  std::size_t stride_ = 1, queries_ = 0;
  std::vector<std::uint8_t> grey_;  // kRows x width_, 255 = no cost row
  std::vector<std::uint8_t> mark_;  // 0 none, 1 explored, 2 hidden path, 3 real path
};

// Throws naming `path` unless OpenCV can write an image there by its extension (checked up
// front, before a run, instead of failing after it).
void check_picture_path(const std::string& path);

}  // namespace seqloc
