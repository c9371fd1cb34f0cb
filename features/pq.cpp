#include "features/pq.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <Eigen/Core>

#include "io/error.hpp"
#include "io/parallel.hpp"
#include "io/splitmix.hpp"

namespace seqloc {

namespace {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
constexpr std::size_t kK = PqCodebook::kCentroids;

std::uint64_t next(std::uint64_t& s) { return splitmix64(s); }

// Row `r` of the concatenation of `data` (global row index) into `out`.
class Rows {
 public:
  explicit Rows(const std::vector<const DescriptorMatrix*>& data) : data_(data) {
    first_.push_back(0);
    for (const auto* m : data_) first_.push_back(first_.back() + m->rows());
  }
  std::size_t size() const { return first_.back(); }
  void get(std::size_t r, float* out) const {
    const auto t = static_cast<std::size_t>(
        std::upper_bound(first_.begin(), first_.end(), r) - first_.begin() - 1);
    data_[t]->row_floats(r - first_[t], out);
  }

 private:
  const std::vector<const DescriptorMatrix*>& data_;
  std::vector<std::size_t> first_;
};

// Index of the smallest of cn2[k] - 2 g[k] (ties to the lower k): the nearest centroid by
// squared L2, the |x|^2 term being the same for every k.
int nearest(const float* g, const float* cn2) {
  int best = 0;
  float bestv = cn2[0] - 2 * g[0];
  for (std::size_t k = 1; k < kK; ++k) {
    const float v = cn2[k] - 2 * g[k];
    if (v < bestv) bestv = v, best = static_cast<int>(k);
  }
  return best;
}

// k-means of the n x dsub values `x` into 256 centroids (rows of the result).
RowMatrix kmeans(const RowMatrix& x, std::size_t iterations, std::uint64_t seed) {
  const auto n = static_cast<std::size_t>(x.rows());
  const auto dsub = x.cols();
  // Start from 256 distinct sampled rows (cycling through all rows when fewer).
  std::vector<std::size_t> perm(n);
  std::iota(perm.begin(), perm.end(), std::size_t{0});
  for (std::size_t i = 0; i + 1 < n && i < kK; ++i)
    std::swap(perm[i], perm[i + next(seed) % (n - i)]);
  RowMatrix c(static_cast<Eigen::Index>(kK), dsub);
  for (std::size_t k = 0; k < kK; ++k) c.row(static_cast<Eigen::Index>(k)) = x.row(static_cast<Eigen::Index>(perm[k % n]));

  std::vector<int> assign(n, -1);
  Eigen::VectorXf cn2(static_cast<Eigen::Index>(kK));
  RowMatrix g;
  constexpr Eigen::Index kChunk = 8192;  // rows a product: 8 MB of distances, not n x 256
  Eigen::MatrixXd sums(static_cast<Eigen::Index>(kK), dsub);
  std::vector<std::size_t> counts(kK);
  for (std::size_t it = 0; it < iterations; ++it) {
    cn2 = c.rowwise().squaredNorm();
    bool moved = false;
    for (Eigen::Index r0 = 0; r0 < x.rows(); r0 += kChunk) {
      const Eigen::Index rows = std::min(kChunk, x.rows() - r0);
      g.noalias() = x.middleRows(r0, rows) * c.transpose();
      for (Eigen::Index i = 0; i < rows; ++i) {
        const auto r = static_cast<std::size_t>(r0 + i);
        const int a = nearest(g.row(i).data(), cn2.data());
        moved |= a != assign[r];
        assign[r] = a;
      }
    }
    if (!moved) break;
    sums.setZero();
    std::fill(counts.begin(), counts.end(), 0);
    for (std::size_t r = 0; r < n; ++r) {
      sums.row(assign[r]) += x.row(static_cast<Eigen::Index>(r)).cast<double>();
      ++counts[static_cast<std::size_t>(assign[r])];
    }
    for (std::size_t k = 0; k < kK; ++k)
      if (counts[k] > 0)
        c.row(static_cast<Eigen::Index>(k)) =
            (sums.row(static_cast<Eigen::Index>(k)) / static_cast<double>(counts[k])).cast<float>();
    // An empty centroid takes half of the largest cluster: a copy of its centroid, the
    // two pushed apart by 1/1024 of each value (in alternating directions).
    for (std::size_t k = 0; k < kK; ++k) {
      if (counts[k] > 0) continue;
      const auto j = static_cast<std::size_t>(
          std::max_element(counts.begin(), counts.end()) - counts.begin());
      if (counts[j] < 2) break;  // fewer distinct rows than centroids: nothing to split
      constexpr float kEps = 1.0f / 1024;
      for (Eigen::Index d = 0; d < dsub; ++d) {
        const float s = (d % 2 == 0) ? kEps : -kEps;
        const float v = c(static_cast<Eigen::Index>(j), d);
        c(static_cast<Eigen::Index>(k), d) = v * (1 + s);
        c(static_cast<Eigen::Index>(j), d) = v * (1 - s);
      }
      counts[k] = counts[j] / 2;
      counts[j] -= counts[k];
    }
  }
  return c;
}

void check_float_input(const DescriptorMatrix& m, std::size_t dims, const char* what) {
  if (m.is_binary())
    throw Error(std::string("PQ ") + what + ": product quantization is for float vectors, got " +
                std::to_string(m.dims()) + "-bit binary codes");
  if (m.dims() != dims)
    throw Error(std::string("PQ ") + what + ": float " + std::to_string(m.dims()) +
                " vectors, expected float " + std::to_string(dims));
}

}  // namespace

std::shared_ptr<const PqCodebook> train_pq(const std::vector<const DescriptorMatrix*>& data,
                                           const PqTrainOptions& options) {
  if (data.empty() || data[0] == nullptr) throw Error("PQ training: no vectors to learn from");
  const std::size_t dims = data[0]->dims();
  for (const auto* m : data) check_float_input(*m, dims, "training");
  const std::size_t msub = options.subquantizers;
  if (msub == 0 || msub > dims || dims % msub != 0)
    throw Error("PQ training: " + std::to_string(msub) + " blocks do not divide float " +
                std::to_string(dims) + " into equal blocks (choose a block count that divides " +
                std::to_string(dims) + ")");
  if (options.sample == 0 || options.iterations == 0)
    throw Error("PQ training: sample and iterations must be >= 1");
  const Rows rows(data);
  if (rows.size() == 0) throw Error("PQ training: no vectors to learn from");
  // The sample is held as float32 (and each block once more while it is learnt).
  const double sample_gb = static_cast<double>(std::min(rows.size(), options.sample)) *
                           static_cast<double>(dims) * 4 / 1e9;
  if (sample_gb > 4.0)
    throw Error("PQ training: a sample of " + std::to_string(std::min(rows.size(), options.sample)) +
                " float " + std::to_string(dims) + " vectors is " +
                std::to_string(static_cast<int>(sample_gb)) +
                " GB; at most 4 GB is learnt from (a smaller sample: at most " +
                std::to_string(static_cast<std::size_t>(1e9 / static_cast<double>(dims))) + ")");

  // The sample: every row, or `sample` distinct rows drawn with the seed (in row order).
  std::vector<std::size_t> chosen(rows.size());
  std::iota(chosen.begin(), chosen.end(), std::size_t{0});
  if (rows.size() > options.sample) {
    std::uint64_t s = options.seed;
    for (std::size_t i = 0; i < options.sample; ++i)
      std::swap(chosen[i], chosen[i + next(s) % (rows.size() - i)]);
    chosen.resize(options.sample);
    std::sort(chosen.begin(), chosen.end());
  }
  RowMatrix x(static_cast<Eigen::Index>(chosen.size()), static_cast<Eigen::Index>(dims));
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    rows.get(chosen[i], x.row(static_cast<Eigen::Index>(i)).data());
    if (!x.row(static_cast<Eigen::Index>(i)).allFinite())
      throw Error("PQ training: vector " + std::to_string(chosen[i]) +
                  " has a NaN or infinite value");
  }

  // Blocks are independent: one task each, each seeded by its block number.
  const std::size_t dsub = dims / msub;
  std::vector<float> centroids(msub * kK * dsub);
  ParallelOptions po;
  po.chunk = options.progress ? std::max<std::size_t>(1, msub / 16) : 0;
  if (options.progress) po.progress = options.progress;
  parallel_for_index(
      msub,
      [&](std::size_t b) {
        const RowMatrix xb = x.middleCols(static_cast<Eigen::Index>(b * dsub),
                                          static_cast<Eigen::Index>(dsub));
        const RowMatrix c = kmeans(xb, options.iterations, options.seed * 0x100000001B3ull + b);
        std::copy(c.data(), c.data() + kK * dsub, centroids.begin() + static_cast<std::ptrdiff_t>(b * kK * dsub));
      },
      po);
  return std::make_shared<const PqCodebook>(dims, msub, std::move(centroids));
}

DescriptorMatrix pq_encode(const DescriptorMatrix& floats,
                           const std::shared_ptr<const PqCodebook>& codebook) {
  if (!codebook) throw Error("PQ encoding: no codebook");
  check_float_input(floats, codebook->dims(), "encoding");
  const std::size_t msub = codebook->subquantizers(), dsub = codebook->sub_dims();
  DescriptorMatrix out = DescriptorMatrix::pq_codes(floats.rows(), codebook);
  // Per block: its centroids and their squared norms.
  std::vector<Eigen::VectorXf> cn2(msub);
  for (std::size_t b = 0; b < msub; ++b)
    cn2[b] = Eigen::Map<const Eigen::VectorXf>(codebook->squared_norms().data() + b * kK,
                                               static_cast<Eigen::Index>(kK));
  // Batches of rows, each one matrix product a block against the block's centroids.
  constexpr std::size_t kBatch = 512;
  const std::size_t batches = (floats.rows() + kBatch - 1) / kBatch;
  parallel_for_index(batches, [&](std::size_t bi) {
    const std::size_t first = bi * kBatch, n = std::min(kBatch, floats.rows() - first);
    RowMatrix x(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(codebook->dims()));
    for (std::size_t r = 0; r < n; ++r) {
      floats.row_floats(first + r, x.row(static_cast<Eigen::Index>(r)).data());
      if (!x.row(static_cast<Eigen::Index>(r)).allFinite())
        throw Error("PQ encoding: vector " + std::to_string(first + r) +
                    " has a NaN or infinite value");
    }
    RowMatrix g;
    for (std::size_t b = 0; b < msub; ++b) {
      const Eigen::Map<const RowMatrix> c(codebook->centroid(b, 0), static_cast<Eigen::Index>(kK),
                                          static_cast<Eigen::Index>(dsub));
      g.noalias() = x.middleCols(static_cast<Eigen::Index>(b * dsub), static_cast<Eigen::Index>(dsub)) *
                    c.transpose();
      for (std::size_t r = 0; r < n; ++r)
        out.mutable_pq_code(first + r)[b] =
            static_cast<std::uint8_t>(nearest(g.row(static_cast<Eigen::Index>(r)).data(), cn2[b].data()));
    }
  });
  return out;
}

PqDistanceTable::PqDistanceTable(const PqCodebook& codebook, const float* query, FloatMetric metric)
    : codebook_(codebook), metric_(metric), table_(codebook.subquantizers() * kK) {
  const std::size_t dsub = codebook.sub_dims();
  const auto d = static_cast<Eigen::Index>(dsub);
  const Eigen::Map<const Eigen::VectorXf> q(query, static_cast<Eigen::Index>(codebook.dims()));
  if (!q.allFinite()) throw Error("PQ distances: the query has a NaN or infinite value");
  query_norm_ = q.norm();
  for (std::size_t b = 0; b < codebook.subquantizers(); ++b) {
    const Eigen::Map<const RowMatrix> c(codebook.centroid(b, 0), static_cast<Eigen::Index>(kK), d);
    const Eigen::Map<const Eigen::RowVectorXf> qb(query + b * dsub, d);
    Eigen::Map<Eigen::VectorXf> t(table_.data() + b * kK, static_cast<Eigen::Index>(kK));
    switch (metric) {
      case FloatMetric::L2: t = (c.rowwise() - qb).rowwise().squaredNorm(); break;
      case FloatMetric::L1: t = (c.rowwise() - qb).cwiseAbs().rowwise().sum(); break;
      case FloatMetric::Cosine: t.noalias() = c * qb.transpose(); break;
    }
  }
}

float PqDistanceTable::distance(const std::uint8_t* code) const {
  const std::size_t msub = codebook_.subquantizers();
  float s = 0;
  for (std::size_t b = 0; b < msub; ++b) s += table_[b * kK + code[b]];
  switch (metric_) {
    case FloatMetric::L2: return std::sqrt(std::max(s, 0.0f));
    case FloatMetric::L1: return s;
    case FloatMetric::Cosine: {
      const float* n2 = codebook_.squared_norms().data();
      float nn = 0;
      for (std::size_t b = 0; b < msub; ++b) nn += n2[b * kK + code[b]];
      const float norm = std::sqrt(nn);
      if (query_norm_ == 0.0f || norm == 0.0f) return 1.0f;  // as float_distance
      return 1.0f - std::clamp(s / (query_norm_ * norm), -1.0f, 1.0f);
    }
  }
  throw Error("PQ distances: unknown metric");
}

void PqDistanceTable::distances(const std::uint8_t* codes, std::size_t n, float* out) const {
  const std::size_t msub = codebook_.subquantizers();
  for (std::size_t i = 0; i < n; ++i) out[i] = distance(codes + i * msub);
}

}  // namespace seqloc
