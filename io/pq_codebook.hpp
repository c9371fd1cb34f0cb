#pragma once
// The codebook of a product quantizer (Jegou, Douze and Schmid, "Product quantization for
// nearest neighbor search", PAMI 2011): a D-dimensional float vector is cut into M blocks
// of D / M consecutive values, and each block is replaced by the index (one byte) of the
// nearest of 256 centroids learnt for that block. A code is M bytes; its vector is the M
// centroids side by side.
//
// This is the data only (what a map stores, what a PQ DescriptorMatrix decodes with);
// learning a codebook, encoding vectors and the asymmetric distances of a query to codes
// are features/pq.hpp.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace seqloc {

class PqCodebook {
 public:
  static constexpr std::size_t kCentroids = 256;  // one byte a block

  // `centroids`: M * 256 * (dims / M) floats, block-major ([block][centroid][value]).
  // Throws seqloc::Error unless dims > 0, 0 < M <= dims, M divides dims, the size
  // matches and every value is finite.
  PqCodebook(std::size_t dims, std::size_t subquantizers, std::vector<float> centroids);

  std::size_t dims() const { return dims_; }
  std::size_t subquantizers() const { return m_; }  // M: bytes a code
  std::size_t sub_dims() const { return dsub_; }    // D / M
  const std::vector<float>& centroids() const { return centroids_; }
  // Centroid k of block `sub` (sub_dims() floats).
  const float* centroid(std::size_t sub, std::size_t k) const {
    return centroids_.data() + (sub * kCentroids + k) * dsub_;
  }
  // Squared norm of each centroid, [block][centroid] (for cosine distances to codes).
  const std::vector<float>& squared_norms() const { return norms2_; }

  // The vector of `code` (M bytes) into `out` (dims() floats).
  void decode(const std::uint8_t* code, float* out) const;
  // Value `d` of the vector of `code`.
  float component(const std::uint8_t* code, std::size_t d) const {
    const std::size_t sub = d / dsub_;
    return centroid(sub, code[sub])[d % dsub_];
  }

  bool operator==(const PqCodebook& o) const {
    return dims_ == o.dims_ && m_ == o.m_ && centroids_ == o.centroids_;
  }
  bool operator!=(const PqCodebook& o) const { return !(*this == o); }

 private:
  std::size_t dims_, m_, dsub_;
  std::vector<float> centroids_;
  std::vector<float> norms2_;
};

}  // namespace seqloc
