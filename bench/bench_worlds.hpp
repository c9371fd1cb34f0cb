#pragma once
// Synthetic worlds shared by the `seqloc bench` suites (graph, hashing, scaling): random
// map descriptors (256-bit codes as LDB gives, unit float vectors as NetVLAD after PCA
// gives), noisy copies of them as queries, a query stream that drives along the map, the
// one-sequence map the Localizer takes, and the percentiles and memory readings the suites
// report. Every generator is a seeded std::mt19937_64: the same seed gives the same world.
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "engine/localizer_config.hpp"
#include "io/descriptor_matrix.hpp"
#include "maps/map.hpp"

namespace seqloc::app {

// Every row of a binary matrix: uniform random bits, row by row and word by word (bits
// past the code's length stay zero).
void fill_random_codes(DescriptorMatrix& codes, std::mt19937_64& rng);
// Every row of a float matrix: a random direction (normal components), unit length; for a
// float16 matrix the same numbers rounded to float16.
void fill_unit_vectors(DescriptorMatrix& vectors, std::mt19937_64& rng);

// `dst` = `src` with each bit flipped with probability 2^-ands (ands = 2: a quarter of the
// bits, 3: an eighth, 4: a sixteenth), over `words` 64-bit words.
void flip_bits(const std::uint64_t* src, std::uint64_t* dst, std::size_t words, int ands,
               std::mt19937_64& rng);
// `dst` = `src` + normal noise whose expected norm is `norm` (per component norm / sqrt(dims));
// scaled back to unit length when `unit` is set.
void add_noise(const float* src, float* dst, std::size_t dims, float norm, bool unit,
               std::mt19937_64& rng);

// A map of random descriptors and a query stream that drives along it: the speed (map
// frames per query) is drawn from U(0.8, 1.2) and held for 20-100 queries, starting at
// map frame `start` and wrapping at the end of the map; each query is its map frame with
// noise (binary: flip_bits with `flip_ands`; float: add_noise with `noise_norm`, unit).
struct DriveWorldParams {
  DescriptorKind kind = DescriptorKind::Binary;
  std::size_t dims = 256;  // bits or floats
  std::size_t frames = 0;
  std::size_t queries = 0;
  std::size_t start = 0;
  int flip_ands = 2;
  float noise_norm = 0.3f;
  std::uint64_t seed = 42;
  // Float maps stored as float16 (a float16 map): each row drawn as float32 and rounded, so
  // that a 4096-d map of 10^6 frames never exists as float32; queries are noisy copies of the
  // rounded rows (float32).
  bool float16 = false;
};
struct DriveWorld {
  DescriptorMatrix map, queries;
  std::vector<std::size_t> truth;  // map frame of each query
};
DriveWorld make_drive_world(const DriveWorldParams& p);

// A map of one sequence ("synthetic") holding `descriptors`, its descriptor spec "external"
// (computed elsewhere: the Localizer checks only kind and size of the queries); a float16
// matrix gives a float16 map.
Map single_sequence_map(DescriptorMatrix descriptors);

// The Localizer set up for a stream that keeps on the map: the constant-speed model, candidates from the index only
// when lost (relocalization_interval 0), and m = -1 so that lost is detectable (with local
// contrast a random frame's cost is about 0, a true match's about -3 on these worlds).
LocalizerConfig tracking_localizer_config();

// Distance between two frames of a map of `frames` frames, along it (`wrap`: around it).
std::size_t frame_distance(std::size_t a, std::size_t b, std::size_t frames, bool wrap);

struct Percentiles {
  double median = 0, p95 = 0, p99 = 0;
};
// Nearest-rank percentiles of the values (zeros when empty).
Percentiles percentiles(std::vector<double> values);

// Resident set size, and its peak since the process started or since reset_peak_rss(),
// in MB (10^6 bytes), from /proc/self.
double rss_mb();
double peak_rss_mb();
// Resets the peak (writes 5 to /proc/self/clear_refs); false where the kernel does not allow it.
bool reset_peak_rss();
// Returns freed heap memory to the system (malloc_trim), so that a later RSS difference is
// the new data only.
void release_free_memory();

}  // namespace seqloc::app
