#pragma once
// Product quantization of float descriptors (the codebook is io/pq_codebook.hpp): learning
// a codebook from a map's vectors, encoding vectors as codes, and the asymmetric distance
// of a float query to codes through a per-query table (Jegou et al. 2011, "ADC").
//
// Why by hand and not FAISS's ProductQuantizer: FAISS trains with k-means over BLAS
// matrix products, and Debian's FAISS 1.7.3 runs on whatever libblas.so.3 the machine has
// (the reference BLAS here: PQ8 of 6000 x 64 took 86 s, docs/scale.md). The k-means below
// computes the same distances with Eigen's own matrix product, vectorised and independent
// of the system BLAS; it is ~100 lines and its results do not depend on the thread count.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "features/distance.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/pq_codebook.hpp"

namespace seqloc {

struct PqTrainOptions {
  std::size_t subquantizers = 64;  // M: bytes a code; must divide the dimension
  std::size_t sample = 10000;      // vectors k-means learns from (all when fewer), seeded
  std::size_t iterations = 20;     // Lloyd iterations a block (fewer when nothing moves)
  std::uint64_t seed = 1;
  // Called with (blocks done, M) as blocks finish (on the calling thread).
  std::function<void(std::size_t, std::size_t)> progress;
};

// Learns a codebook from the rows of float matrices (any storage, the same dims; binary
// ones are refused). Each block's 256 centroids come from k-means on that block's values,
// started from sampled rows; an emptied centroid is split off the largest cluster. The
// same inputs and options give the same codebook. Throws seqloc::Error naming the problem
// (no rows, M not dividing the dimension, a NaN).
std::shared_ptr<const PqCodebook> train_pq(const std::vector<const DescriptorMatrix*>& data,
                                           const PqTrainOptions& options);

// Every row of a float matrix (any storage) as PQ codes of `codebook`: each block's nearest
// centroid by squared L2 (ties to the lower index).
DescriptorMatrix pq_encode(const DescriptorMatrix& floats,
                           const std::shared_ptr<const PqCodebook>& codebook);

// The asymmetric distances of one float query to PQ codes: a table of M x 256 partial
// distances built once (about 256 x D operations), then M lookups a code. Gives, within
// float rounding, float_distance(query, decoded code, metric) for every metric (L2, L1 and
// cosine all split over blocks); used where many codes are costed against one query (the
// exhaustive candidate scan). Throws for a query with a NaN or infinite value.
class PqDistanceTable {
 public:
  PqDistanceTable(const PqCodebook& codebook, const float* query, FloatMetric metric);
  float distance(const std::uint8_t* code) const;
  // `n` codes of M bytes each, contiguous.
  void distances(const std::uint8_t* codes, std::size_t n, float* out) const;

 private:
  const PqCodebook& codebook_;
  FloatMetric metric_;
  float query_norm_ = 0;
  std::vector<float> table_;  // [block][centroid]
};

}  // namespace seqloc
