// Float distances through Eigen. One query against N rows is memory-bound, so it goes row
// by row (exact, one pass over the references); N queries against M rows use a matrix
// product for L2 and cosine, which is where the arithmetic is.
#include "features/distance.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "features/pq.hpp"
#include "io/error.hpp"

namespace seqloc {
namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstRows = Eigen::Map<const RowMatrix>;
using ConstVector = Eigen::Map<const Eigen::RowVectorXf>;

ConstRows rows_of(const DescriptorMatrix& m) {
  return ConstRows(static_cast<const float*>(m.data()), static_cast<Eigen::Index>(m.rows()),
                   static_cast<Eigen::Index>(m.dims()));
}

void check_float(const DescriptorMatrix& m, const char* role) {
  if (m.is_binary())
    throw Error(std::string("float distance: the ") + role +
                " matrix holds binary codes, expected float vectors");
}

// 1 - cos from a dot product and the two norms; zero vectors are at distance 1 (as far
// from everything as an orthogonal vector) and rounding never leaves [0, 2].
float cosine_from(float dot, float norm_a, float norm_b) {
  if (norm_a == 0.0f || norm_b == 0.0f) return 1.0f;
  const float c = std::clamp(dot / (norm_a * norm_b), -1.0f, 1.0f);
  return 1.0f - c;
}

}  // namespace

std::string to_string(FloatMetric metric) {
  switch (metric) {
    case FloatMetric::L2:
      return "l2";
    case FloatMetric::Cosine:
      return "cosine";
    case FloatMetric::L1:
      return "l1";
  }
  return "unknown";
}

FloatMetric parse_float_metric(const std::string& name) {
  if (name == "l2") return FloatMetric::L2;
  if (name == "cosine") return FloatMetric::Cosine;
  if (name == "l1" || name == "sad") return FloatMetric::L1;
  throw Error("float metric: '" + name + "' is not one of l2, cosine, l1 (sad)");
}

float float_distance(const float* a, const float* b, std::size_t dims, FloatMetric metric) {
  if (dims == 0) throw Error("float distance: vectors must have at least one dimension");
  const auto n = static_cast<Eigen::Index>(dims);
  const ConstVector va(a, n), vb(b, n);
  switch (metric) {
    case FloatMetric::L2:
      return (va - vb).norm();
    case FloatMetric::Cosine:
      return cosine_from(va.dot(vb), va.norm(), vb.norm());
    case FloatMetric::L1:
      return (va - vb).cwiseAbs().sum();
  }
  throw Error("float distance: unknown metric");
}

namespace {
void float_rows_to_many(const float* query, const ConstRows& r, float* out, FloatMetric metric);
}  // namespace

float float_distance(const float* a, const DescriptorMatrix& m, std::size_t row,
                     FloatMetric metric) {
  check_float(m, "reference");
  if (m.is_float32()) return float_distance(a, m.vec(row), m.dims(), metric);
  thread_local std::vector<float> decoded;
  decoded.resize(m.dims());
  m.row_floats(row, decoded.data());
  return float_distance(a, decoded.data(), m.dims(), metric);
}

void float_one_to_many(const float* query, const DescriptorMatrix& refs, float* out,
                       FloatMetric metric) {
  check_float(refs, "reference");
  if (refs.is_float32()) {
    float_rows_to_many(query, rows_of(refs), out, metric);
    return;
  }
  if (refs.is_pq()) {
    if (refs.rows() > 0)
      PqDistanceTable(*refs.pq_codebook(), query, metric).distances(refs.pq_code(0), refs.rows(), out);
    return;
  }
  // Blocks of rows decoded into a buffer that stays in cache, then the float32 kernel.
  const std::size_t dims = refs.dims();
  const std::size_t block = std::max<std::size_t>(1, (std::size_t{1} << 16) / dims);
  thread_local std::vector<float> decoded;
  decoded.resize(block * dims);
  for (std::size_t first = 0; first < refs.rows(); first += block) {
    const std::size_t n = std::min(block, refs.rows() - first);
    float16_to_float32(refs.half_vec(first), decoded.data(), n * dims);
    float_rows_to_many(query,
                       ConstRows(decoded.data(), static_cast<Eigen::Index>(n),
                                 static_cast<Eigen::Index>(dims)),
                       out + first, metric);
  }
}

namespace {
void float_rows_to_many(const float* query, const ConstRows& r, float* out, FloatMetric metric) {
  const ConstVector q(query, r.cols());
  switch (metric) {
    case FloatMetric::L2:
      for (Eigen::Index i = 0; i < r.rows(); ++i) out[i] = (r.row(i) - q).norm();
      return;
    case FloatMetric::Cosine: {
      const float qn = q.norm();
      for (Eigen::Index i = 0; i < r.rows(); ++i)
        out[i] = cosine_from(r.row(i).dot(q), qn, r.row(i).norm());
      return;
    }
    case FloatMetric::L1:
      for (Eigen::Index i = 0; i < r.rows(); ++i) out[i] = (r.row(i) - q).cwiseAbs().sum();
      return;
  }
  throw Error("float distance: unknown metric");
}
}  // namespace

std::vector<float> float_one_to_many(const float* query, const DescriptorMatrix& refs,
                                     FloatMetric metric) {
  std::vector<float> out(refs.rows());
  float_one_to_many(query, refs, out.data(), metric);
  return out;
}

FloatDistanceMatrix float_many_to_many(const DescriptorMatrix& queries,
                                       const DescriptorMatrix& refs, FloatMetric metric) {
  check_float(queries, "query");
  check_float(refs, "reference");
  if (!queries.is_float32() || !refs.is_float32()) {
    const DescriptorMatrix q32 = !queries.is_float32() ? queries.to_float32() : DescriptorMatrix();
    const DescriptorMatrix r32 = !refs.is_float32() ? refs.to_float32() : DescriptorMatrix();
    return float_many_to_many(!queries.is_float32() ? q32 : queries,
                              !refs.is_float32() ? r32 : refs, metric);
  }
  if (queries.dims() != refs.dims())
    throw Error("float distance: queries have " + std::to_string(queries.dims()) +
                " dimensions, references " + std::to_string(refs.dims()));
  const ConstRows q = rows_of(queries);
  const ConstRows r = rows_of(refs);
  FloatDistanceMatrix out(q.rows(), r.rows());
  if (q.rows() == 0 || r.rows() == 0) return out;

  switch (metric) {
    case FloatMetric::L2: {
      const Eigen::VectorXf qn = q.rowwise().squaredNorm();
      const Eigen::RowVectorXf rn = r.rowwise().squaredNorm().transpose();
      out.noalias() = q * r.transpose();
      for (Eigen::Index i = 0; i < out.rows(); ++i)
        for (Eigen::Index j = 0; j < out.cols(); ++j)
          out(i, j) = std::sqrt(std::max(0.0f, qn(i) + rn(j) - 2.0f * out(i, j)));
      return out;
    }
    case FloatMetric::Cosine: {
      const Eigen::VectorXf qn = q.rowwise().norm();
      const Eigen::RowVectorXf rn = r.rowwise().norm().transpose();
      out.noalias() = q * r.transpose();
      for (Eigen::Index i = 0; i < out.rows(); ++i)
        for (Eigen::Index j = 0; j < out.cols(); ++j)
          out(i, j) = cosine_from(out(i, j), qn(i), rn(j));
      return out;
    }
    case FloatMetric::L1:
      for (Eigen::Index i = 0; i < q.rows(); ++i)
        out.row(i) = (r.rowwise() - q.row(i)).cwiseAbs().rowwise().sum().transpose();
      return out;
  }
  throw Error("float distance: unknown metric");
}

}  // namespace seqloc
