#pragma once
// Cost sources the search can run on: descriptors of the current query against a map's
// descriptors (any kind), and a precomputed cost or similarity matrix.
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "features/distance.hpp"
#include "graph/search_types.hpp"
#include "io/descriptor_matrix.hpp"

namespace seqloc {

// Hamming distance (binary codes) or a float metric (float vectors), between the current
// query descriptor and frame j of sequence t. The reference matrices must outlive it.
class DescriptorCosts : public QueryCosts {
 public:
  DescriptorCosts(std::vector<const DescriptorMatrix*> sequences,
                  FloatMetric metric = FloatMetric::L2);
  // The query: one row of `query` (same kind and dims as the map; checked).
  void set_query(const DescriptorMatrix& query, std::size_t row);

  float cost(std::uint32_t sequence, std::uint32_t frame) const override;
  void costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
             float* out) const override;

  DescriptorKind kind() const { return kind_; }
  std::size_t dims() const { return dims_; }
  std::vector<std::uint32_t> lengths() const;

 private:
  std::vector<const DescriptorMatrix*> sequences_;
  FloatMetric metric_;
  DescriptorKind kind_;
  std::size_t dims_;
  const std::uint64_t* code_ = nullptr;
  const float* vec_ = nullptr;
  std::vector<float> query_buf_;  // a float16 query row, decoded
  mutable std::vector<std::uint32_t> scratch_;
  mutable std::vector<float> decoded_;  // float16 rows of costs(), decoded
};

// A precomputed matrix, rows = queries, columns = frames of one reference sequence.
// Similarities (higher = more alike) become costs as 1 - s (cosine similarity -> cosine
// distance); costs are used as they are.
class MatrixCosts : public QueryCosts {
 public:
  enum class Values { Cost, Similarity };
  MatrixCosts(std::size_t rows, std::size_t cols, std::vector<float> values, Values kind);
  // Reads `.npy` (any float dtype) or the public tools' text format ("rows cols" then
  // row-major values), chosen by the file's extension.
  static MatrixCosts load(const std::string& path, Values kind);

  void set_query(std::size_t row);
  std::size_t rows() const { return rows_; }
  std::size_t cols() const { return cols_; }
  float cost(std::uint32_t sequence, std::uint32_t frame) const override;
  void costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
             float* out) const override;
  // The current row, or any row (for an exhaustive candidate scan).
  const float* row() const { return values_.data() + row_ * cols_; }
  const float* row_values(std::size_t r) const { return values_.data() + r * cols_; }

 private:
  std::size_t rows_, cols_;
  std::vector<float> values_;  // converted to costs
  std::size_t row_ = 0;
};

// A past query's costs, each (sequence, frame) computed once: the traced relocalization
// candidates ask the same past query and frame again and again (Nordland, the speed model:
// 31% of the costs one query's traces ask for are distinct, 14.5% over the run), so a float
// descriptor (an evaluation 0.05 - 1 us) is costed once. Measured (the speed model, the same
// answers): Nordland thumbnails (2048-d) p99 4126 -> 1800 us a query; `bench scaling
// --config`, 10^5 x 4096, p99 8445 -> 5006 us. Not used for binary codes: a 256-bit Hamming
// cost (~5 ns) is cheaper than the lookup. The search's evaluation counts still count the
// costs it asks for. `inner` must outlive it.
class RememberedCosts : public QueryCosts {
 public:
  void reset(const QueryCosts* inner);
  float cost(std::uint32_t sequence, std::uint32_t frame) const override;
  void costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
             float* out) const override;
  // Costs the inner source computed since reset().
  std::size_t computed() const { return computed_; }

 private:
  static std::uint64_t key(std::uint32_t sequence, std::uint32_t frame) {
    return (std::uint64_t{sequence} << 32) | frame;
  }
  const QueryCosts* inner_ = nullptr;
  mutable std::unordered_map<std::uint64_t, float> memo_;
  mutable std::size_t computed_ = 0;
};

// The last few query descriptors, as the search's QueryHistory: each query is pushed after
// its own costs were set up; past(age) costs the query `age` pushes before the newest.
class DescriptorHistory : public QueryHistory {
 public:
  // `like` gives the map and metric; `capacity` queries are kept (the newest among them).
  DescriptorHistory(const DescriptorCosts& like, std::size_t capacity);
  DescriptorHistory(const DescriptorHistory&) = delete;  // remembered_ points into costs_
  DescriptorHistory& operator=(const DescriptorHistory&) = delete;
  void push(const DescriptorMatrix& query, std::size_t row);
  void clear() { pushed_ = 0; }
  std::size_t depth() const override;
  const QueryCosts& past(std::size_t age) const override;

 private:
  DescriptorMatrix ring_;
  std::vector<DescriptorCosts> costs_;
  std::vector<RememberedCosts> remembered_;  // float maps: costs_ through a memo
  std::size_t pushed_ = 0;
};

// The rows before the current one of a cost matrix, as a QueryHistory.
class MatrixHistory : public QueryHistory {
 public:
  MatrixHistory(const MatrixCosts& matrix, std::size_t capacity);
  // The current row (the matrix's set_query row); rows since `first` count as history.
  void set_row(std::size_t row);
  void restart() { first_ = row_ + 1; }
  std::size_t depth() const override;
  const QueryCosts& past(std::size_t age) const override;

 private:
  class Row : public QueryCosts {
   public:
    const float* values = nullptr;
    float cost(std::uint32_t, std::uint32_t frame) const override { return values[frame]; }
    void costs(std::uint32_t, std::uint32_t first, std::uint32_t count, float* out) const override;
  };
  const MatrixCosts& matrix_;
  std::size_t capacity_;
  std::size_t row_ = 0, first_ = 0;
  std::vector<Row> rows_;  // rows_[age - 1]
};

// The k lowest-cost frames of the current query over the whole map, by scanning every
// frame (the plain candidate search the index issue replaces; also its oracle).
std::vector<FrameRef> exhaustive_candidates(const QueryCosts& costs, const ReferenceLayout& layout,
                                            std::size_t k);

}  // namespace seqloc
