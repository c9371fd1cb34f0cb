#include "graph/cost_sources.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "io/error.hpp"
#include "io/npy.hpp"
#include "io/text_descriptors.hpp"

namespace seqloc {

DescriptorCosts::DescriptorCosts(std::vector<const DescriptorMatrix*> sequences, FloatMetric metric)
    : sequences_(std::move(sequences)), metric_(metric) {
  if (sequences_.empty()) throw Error("descriptor costs: the map has no sequences");
  kind_ = sequences_[0]->kind();
  dims_ = sequences_[0]->dims();
  for (std::size_t t = 0; t < sequences_.size(); ++t) {
    if (sequences_[t]->kind() != kind_ || sequences_[t]->dims() != dims_)
      throw Error("descriptor costs: sequence " + std::to_string(t) +
                  " has descriptors of another kind or size than sequence 0");
  }
}

void DescriptorCosts::set_query(const DescriptorMatrix& query, std::size_t row) {
  if (query.kind() != kind_ || query.dims() != dims_)
    throw Error("query descriptor is " + to_string(query.kind()) + " with " +
                std::to_string(query.dims()) + " dims but the map holds " + to_string(kind_) +
                " with " + std::to_string(dims_));
  if (kind_ == DescriptorKind::Binary) {
    code_ = query.code(row);
  } else {
    if (!query.is_float32()) {  // decoded once, costed as float32
      query_buf_.resize(dims_);
      query.row_floats(row, query_buf_.data());
      vec_ = query_buf_.data();
    } else {
      vec_ = query.vec(row);
    }
    for (std::size_t k = 0; k < dims_; ++k)
      if (!std::isfinite(vec_[k]))
        throw Error("query descriptor " + std::to_string(row) + " has a NaN or infinite value");
  }
}

float DescriptorCosts::cost(std::uint32_t sequence, std::uint32_t frame) const {
  const DescriptorMatrix& m = *sequences_[sequence];
  if (kind_ == DescriptorKind::Binary)
    return static_cast<float>(hamming_distance(code_, m.code(frame), m.words_per_row()));
  return float_distance(vec_, m, frame, metric_);
}

void DescriptorCosts::costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
                            float* out) const {
  if (count == 0) return;
  const DescriptorMatrix& m = *sequences_[sequence];
  if (kind_ == DescriptorKind::Binary) {
    scratch_.resize(count);
    hamming_one_to_many(code_, m.code(first), count, m.words_per_row(), scratch_.data());
    for (std::uint32_t k = 0; k < count; ++k) out[k] = static_cast<float>(scratch_[k]);
    return;
  }
  if (m.is_pq()) {
    // Each row decoded (M copies of D / M values), then costed as float32: the same numbers
    // as cost(). Decoding beats a per-query table of asymmetric distances (256 x D
    // operations) while the search costs fewer than ~256 frames a query, which tracking
    // does; the exhaustive candidate scan uses the table (float_one_to_many).
    decoded_.resize(dims_);
    for (std::uint32_t k = 0; k < count; ++k) {
      m.row_floats(first + k, decoded_.data());
      out[k] = float_distance(vec_, decoded_.data(), dims_, metric_);
    }
    return;
  }
  if (m.is_float16()) {
    // Rows decoded a block at a time (one conversion call, not one per row), then costed
    // as float32 rows: the same numbers as cost() gives frame by frame.
    const std::uint32_t block =
        std::max<std::uint32_t>(1, static_cast<std::uint32_t>((std::size_t{1} << 14) / dims_));
    decoded_.resize(std::size_t{block} * dims_);
    for (std::uint32_t done = 0; done < count; done += block) {
      const std::uint32_t n = std::min(block, count - done);
      float16_to_float32(m.half_vec(first + done), decoded_.data(), std::size_t{n} * dims_);
      for (std::uint32_t k = 0; k < n; ++k)
        out[done + k] = float_distance(vec_, decoded_.data() + std::size_t{k} * dims_, dims_, metric_);
    }
    return;
  }
  for (std::uint32_t k = 0; k < count; ++k)
    out[k] = float_distance(vec_, m.vec(first + k), dims_, metric_);
}

std::vector<std::uint32_t> DescriptorCosts::lengths() const {
  std::vector<std::uint32_t> l;
  for (const auto* s : sequences_) l.push_back(static_cast<std::uint32_t>(s->rows()));
  return l;
}

MatrixCosts::MatrixCosts(std::size_t rows, std::size_t cols, std::vector<float> values, Values kind)
    : rows_(rows), cols_(cols), values_(std::move(values)) {
  if (rows == 0 || cols == 0) throw Error("cost matrix is empty");
  if (values_.size() != rows * cols)
    throw Error("cost matrix has " + std::to_string(values_.size()) + " values, expected " +
                std::to_string(rows) + " x " + std::to_string(cols));
  for (std::size_t k = 0; k < values_.size(); ++k) {
    if (!std::isfinite(values_[k]))
      throw Error("cost matrix value at row " + std::to_string(k / cols) + ", column " +
                  std::to_string(k % cols) + " is not a finite number");
    if (kind == Values::Similarity) values_[k] = 1.0f - values_[k];
  }
}

MatrixCosts MatrixCosts::load(const std::string& path, Values kind) {
  const bool npy = path.size() >= 4 && path.compare(path.size() - 4, 4, ".npy") == 0;
  FloatMatrix m = npy ? read_npy_float_matrix(path) : read_text_matrix(path);
  try {
    return MatrixCosts(m.rows, m.cols, std::move(m.values), kind);
  } catch (const Error& e) {
    throw make_error(path, e.what());
  }
}

void MatrixCosts::set_query(std::size_t row) {
  if (row >= rows_)
    throw Error("cost matrix has " + std::to_string(rows_) + " query rows; row " +
                std::to_string(row) + " asked for");
  row_ = row;
}

float MatrixCosts::cost(std::uint32_t, std::uint32_t frame) const {
  return values_[row_ * cols_ + frame];
}

void MatrixCosts::costs(std::uint32_t, std::uint32_t first, std::uint32_t count, float* out) const {
  std::copy_n(values_.data() + row_ * cols_ + first, count, out);
}

std::vector<FrameRef> exhaustive_candidates(const QueryCosts& costs, const ReferenceLayout& layout,
                                            std::size_t k) {
  std::vector<std::pair<float, FrameRef>> all;
  std::vector<float> row;
  for (std::uint32_t t = 0; t < layout.sequence_count(); ++t) {
    const std::uint32_t len = layout.sequence_length(t);
    row.resize(len);
    costs.costs(t, 0, len, row.data());
    for (std::uint32_t j = 0; j < len; ++j) all.push_back({row[j], FrameRef{t, j}});
  }
  k = std::min(k, all.size());
  auto less = [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    if (a.second.sequence != b.second.sequence) return a.second.sequence < b.second.sequence;
    return a.second.frame < b.second.frame;
  };
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end(), less);
  std::vector<FrameRef> out;
  for (std::size_t i = 0; i < k; ++i) out.push_back(all[i].second);
  return out;
}

void RememberedCosts::reset(const QueryCosts* inner) {
  inner_ = inner;
  memo_.clear();
  computed_ = 0;
}

float RememberedCosts::cost(std::uint32_t sequence, std::uint32_t frame) const {
  const auto [it, inserted] = memo_.try_emplace(key(sequence, frame), 0.0f);
  if (inserted) {
    it->second = inner_->cost(sequence, frame);
    ++computed_;
  }
  return it->second;
}

void RememberedCosts::costs(std::uint32_t sequence, std::uint32_t first, std::uint32_t count,
                            float* out) const {
  std::uint32_t k = 0;
  while (k < count) {
    const auto it = memo_.find(key(sequence, first + k));
    if (it != memo_.end()) {
      out[k++] = it->second;
      continue;
    }
    // A run of frames not costed yet: one call of the inner source, then remembered.
    std::uint32_t end = k + 1;
    while (end < count && memo_.find(key(sequence, first + end)) == memo_.end()) ++end;
    inner_->costs(sequence, first + k, end - k, out + k);
    for (std::uint32_t i = k; i < end; ++i) memo_.emplace(key(sequence, first + i), out[i]);
    computed_ += end - k;
    k = end;
  }
}

DescriptorHistory::DescriptorHistory(const DescriptorCosts& like, std::size_t capacity)
    : ring_(like.kind() == DescriptorKind::Binary ? DescriptorMatrix::binary(capacity, like.dims())
                                                  : DescriptorMatrix::floats(capacity, like.dims())),
      costs_(capacity, like),
      remembered_(like.kind() == DescriptorKind::Binary ? 0 : capacity) {
  if (capacity == 0) throw Error("query history: the capacity must be at least 1");
}

void DescriptorHistory::push(const DescriptorMatrix& query, std::size_t row) {
  const std::size_t slot = pushed_ % ring_.rows();
  if (ring_.is_binary())
    std::copy_n(query.code(row), ring_.words_per_row(), ring_.mutable_code(slot));
  else if (query.is_binary() || query.dims() != ring_.dims())
    costs_[slot].set_query(query, row);  // throws: another kind or size than the map's
  else
    query.row_floats(row, ring_.mutable_vec(slot));
  costs_[slot].set_query(ring_, slot);
  if (!remembered_.empty()) remembered_[slot].reset(&costs_[slot]);
  ++pushed_;
}

std::size_t DescriptorHistory::depth() const {
  return pushed_ == 0 ? 0 : std::min(pushed_ - 1, ring_.rows() - 1);
}

const QueryCosts& DescriptorHistory::past(std::size_t age) const {
  if (age == 0 || age > depth())
    throw Error("query history: no query " + std::to_string(age) + " back (" +
                std::to_string(depth()) + " kept)");
  const std::size_t slot = (pushed_ - 1 - age) % ring_.rows();
  if (!remembered_.empty()) return remembered_[slot];
  return costs_[slot];
}

MatrixHistory::MatrixHistory(const MatrixCosts& matrix, std::size_t capacity)
    : matrix_(matrix), capacity_(capacity), rows_(capacity) {}

void MatrixHistory::set_row(std::size_t row) {
  if (row >= matrix_.rows())
    throw Error("query history: row " + std::to_string(row) + " of " +
                std::to_string(matrix_.rows()));
  row_ = row;
  for (std::size_t age = 1; age <= depth(); ++age)
    rows_[age - 1].values = matrix_.row_values(row - age);
}

std::size_t MatrixHistory::depth() const {
  return row_ < first_ ? 0 : std::min(row_ - first_, capacity_);
}

const QueryCosts& MatrixHistory::past(std::size_t age) const {
  if (age == 0 || age > depth())
    throw Error("query history: no row " + std::to_string(age) + " back (" +
                std::to_string(depth()) + " kept)");
  return rows_[age - 1];
}

void MatrixHistory::Row::costs(std::uint32_t, std::uint32_t first, std::uint32_t count,
                               float* out) const {
  std::copy_n(values + first, count, out);
}

}  // namespace seqloc
