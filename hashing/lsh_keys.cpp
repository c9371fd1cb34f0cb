#include "hashing/lsh_keys.hpp"

#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include "features/distance.hpp"
#include "io/error.hpp"

namespace seqloc {

LshKeys::LshKeys(const LshParams& params, DescriptorKind kind, std::size_t dims, const char* what)
    : params_(params), kind_(kind), dims_(dims) {
  std::mt19937_64 rng(params_.seed);
  if (kind == DescriptorKind::Binary) {
    if (dims < params_.key)
      throw Error(std::string(what) + ": key of " + std::to_string(params_.key) +
                  " bits is longer than the " + std::to_string(dims) + "-bit codes");
    // Each table's key: `key` distinct bit positions of a seeded shuffle, so the same seed
    // and code length give the same tables on every machine (std::shuffle's algorithm is
    // the library's, so the shuffle is written out).
    positions_.assign(params_.tables, {});
    std::vector<std::uint16_t> all(dims);
    for (std::size_t t = 0; t < params_.tables; ++t) {
      std::iota(all.begin(), all.end(), std::uint16_t{0});
      for (std::size_t i = 0; i < params_.key; ++i) {
        const std::size_t j = i + static_cast<std::size_t>(rng() % (dims - i));
        std::swap(all[i], all[j]);
      }
      positions_[t].assign(all.begin(), all.begin() + params_.key);
    }
    return;
  }
  // Normal directions by Box-Muller from the PRNG's 53-bit uniforms (std::normal_distribution
  // is the library's own algorithm; this is the same on every machine).
  directions_.resize(std::size_t{params_.tables} * params_.key * dims);
  auto uniform = [&] { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1.0p-53; };
  for (std::size_t i = 0; i < directions_.size(); i += 2) {
    const double r = std::sqrt(-2.0 * std::log(uniform())), a = 6.283185307179586 * uniform();
    directions_[i] = static_cast<float>(r * std::cos(a));
    if (i + 1 < directions_.size()) directions_[i + 1] = static_cast<float>(r * std::sin(a));
  }
}

std::uint32_t LshKeys::key(const DescriptorMatrix& m, std::size_t row, std::size_t table) const {
  std::uint32_t key = 0;
  if (kind_ == DescriptorKind::Binary) {
    const std::uint64_t* code = m.code(row);
    const auto& p = positions_[table];
    for (std::size_t i = 0; i < p.size(); ++i)
      key |= static_cast<std::uint32_t>((code[p[i] >> 6] >> (p[i] & 63)) & 1u) << i;
    return key;
  }
  std::vector<float> buf;
  const float* v = float_row(m, row, buf);
  const float* d = directions_.data() + table * params_.key * dims_;
  for (std::size_t i = 0; i < params_.key; ++i, d += dims_) {
    float dot = 0;  // in index order, so the sign is the same everywhere for one binary
    for (std::size_t j = 0; j < dims_; ++j) dot += d[j] * v[j];
    key |= static_cast<std::uint32_t>(dot >= 0) << i;
  }
  return key;
}

void LshKeys::probes(std::uint32_t key, std::vector<std::uint32_t>& out) const {
  out.assign(1, key);
  if (params_.probe >= 1)
    for (std::uint32_t a = 0; a < params_.key; ++a) {
      out.push_back(key ^ (1u << a));
      if (params_.probe >= 2)
        for (std::uint32_t b = a + 1; b < params_.key; ++b)
          out.push_back(key ^ (1u << a) ^ (1u << b));
    }
}

std::size_t LshKeys::memory_bytes() const {
  std::size_t bytes = directions_.capacity() * sizeof(float);
  for (const auto& p : positions_) bytes += p.capacity() * sizeof(std::uint16_t);
  return bytes;
}

}  // namespace seqloc
