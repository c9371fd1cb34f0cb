#include "io/pq_codebook.hpp"

#include <cmath>
#include <cstring>
#include <string>

#include "io/error.hpp"

namespace seqloc {

PqCodebook::PqCodebook(std::size_t dims, std::size_t subquantizers, std::vector<float> centroids)
    : dims_(dims), m_(subquantizers), dsub_(0), centroids_(std::move(centroids)) {
  if (dims_ == 0) throw Error("PQ codebook: vectors must have at least one dimension");
  if (m_ == 0 || m_ > dims_ || dims_ % m_ != 0)
    throw Error("PQ codebook: " + std::to_string(m_) + " blocks do not divide float " +
                std::to_string(dims_) + " into equal blocks (the block count must divide the "
                "dimension)");
  dsub_ = dims_ / m_;
  const std::size_t want = m_ * kCentroids * dsub_;
  if (centroids_.size() != want)
    throw Error("PQ codebook: " + std::to_string(centroids_.size()) + " centroid values, " +
                std::to_string(m_) + " blocks x 256 centroids x " + std::to_string(dsub_) +
                " values need " + std::to_string(want));
  norms2_.assign(m_ * kCentroids, 0.0f);
  for (std::size_t i = 0; i < m_ * kCentroids; ++i) {
    const float* c = centroids_.data() + i * dsub_;
    float s = 0;
    for (std::size_t d = 0; d < dsub_; ++d) {
      if (!std::isfinite(c[d]))
        throw Error("PQ codebook: centroid " + std::to_string(i % kCentroids) + " of block " +
                    std::to_string(i / kCentroids) + " has a NaN or infinite value");
      s += c[d] * c[d];
    }
    norms2_[i] = s;
  }
}

void PqCodebook::decode(const std::uint8_t* code, float* out) const {
  for (std::size_t sub = 0; sub < m_; ++sub)
    std::memcpy(out + sub * dsub_, centroid(sub, code[sub]), dsub_ * sizeof(float));
}

}  // namespace seqloc
