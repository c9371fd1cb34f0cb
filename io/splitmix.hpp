#pragma once
// splitmix64 (Steele, Lea and Flood 2014): a small PRNG whose sequence is the same with every
// standard library and machine (std::uniform_int_distribution is not specified bit for bit),
// for the seeded choices that must be reproducible: kd-tree splits, PQ training samples,
// synthetic matrices, bench worlds.
#include <cstdint>

namespace seqloc {

// The next value of the stream whose state is `state` (advanced).
inline std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace seqloc
