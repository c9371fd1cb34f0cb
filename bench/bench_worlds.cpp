#include "bench/bench_worlds.hpp"

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "features/describer.hpp"
#include "features/distance.hpp"

namespace seqloc::app {

void fill_random_codes(DescriptorMatrix& codes, std::mt19937_64& rng) {
  const std::size_t words = codes.words_per_row();
  const std::size_t bits = codes.dims();
  const std::uint64_t last = bits % 64 == 0 ? ~0ULL : (1ULL << (bits % 64)) - 1;
  for (std::size_t r = 0; r < codes.rows(); ++r) {
    std::uint64_t* c = codes.mutable_code(r);
    for (std::size_t w = 0; w < words; ++w) c[w] = rng();
    c[words - 1] &= last;
  }
}

void fill_unit_vectors(DescriptorMatrix& vectors, std::mt19937_64& rng) {
  std::normal_distribution<float> g(0.0f, 1.0f);
  const std::size_t dims = vectors.dims();
  std::vector<float> row(vectors.is_float16() ? dims : 0);
  for (std::size_t r = 0; r < vectors.rows(); ++r) {
    float* v = vectors.is_float16() ? row.data() : vectors.mutable_vec(r);
    double ss = 0;
    for (std::size_t k = 0; k < dims; ++k) {
      v[k] = g(rng);
      ss += static_cast<double>(v[k]) * v[k];
    }
    const float inv = static_cast<float>(1.0 / std::sqrt(ss));
    for (std::size_t k = 0; k < dims; ++k) v[k] *= inv;
    if (vectors.is_float16()) float32_to_float16(v, vectors.mutable_half_vec(r), dims);
  }
}

void flip_bits(const std::uint64_t* src, std::uint64_t* dst, std::size_t words, int ands,
               std::mt19937_64& rng) {
  for (std::size_t w = 0; w < words; ++w) {
    std::uint64_t mask = rng();
    for (int i = 1; i < ands; ++i) mask &= rng();
    dst[w] = src[w] ^ mask;
  }
}

void add_noise(const float* src, float* dst, std::size_t dims, float norm, bool unit,
               std::mt19937_64& rng) {
  std::normal_distribution<float> g(0.0f, 1.0f);
  const float sigma = norm / std::sqrt(static_cast<float>(dims));
  double ss = 0;
  for (std::size_t k = 0; k < dims; ++k) {
    dst[k] = src[k] + sigma * g(rng);
    ss += static_cast<double>(dst[k]) * dst[k];
  }
  if (!unit || ss <= 0) return;
  const float inv = static_cast<float>(1.0 / std::sqrt(ss));
  for (std::size_t k = 0; k < dims; ++k) dst[k] *= inv;
}

DriveWorld make_drive_world(const DriveWorldParams& p) {
  DriveWorld w;
  std::mt19937_64 rng(p.seed);
  const bool binary = p.kind == DescriptorKind::Binary;
  w.map = binary      ? DescriptorMatrix::binary(p.frames, p.dims)
          : p.float16 ? DescriptorMatrix::floats16(p.frames, p.dims)
                      : DescriptorMatrix::floats(p.frames, p.dims);
  w.queries = binary ? DescriptorMatrix::binary(p.queries, p.dims)
                     : DescriptorMatrix::floats(p.queries, p.dims);
  if (binary)
    fill_random_codes(w.map, rng);
  else
    fill_unit_vectors(w.map, rng);
  if (p.frames == 0) return w;
  std::uniform_real_distribution<double> speed(0.8, 1.2);
  std::uniform_int_distribution<int> hold(20, 100);
  double pos = static_cast<double>(p.start);
  double v = speed(rng);
  int left = hold(rng);
  w.truth.reserve(p.queries);
  std::vector<float> row;
  for (std::size_t q = 0; q < p.queries; ++q) {
    const std::size_t j = static_cast<std::size_t>(pos) % p.frames;
    w.truth.push_back(j);
    if (binary)
      flip_bits(w.map.code(j), w.queries.mutable_code(q), w.map.words_per_row(), p.flip_ands, rng);
    else
      add_noise(float_row(w.map, j, row), w.queries.mutable_vec(q), p.dims, p.noise_norm, true,
                rng);
    if (--left == 0) v = speed(rng), left = hold(rng);
    pos += v;
  }
  return w;
}

Map single_sequence_map(DescriptorMatrix descriptors) {
  DescriptorSpec spec;
  spec.kind = descriptors.kind();
  spec.dims = descriptors.dims();
  spec.method = "external";
  Map map(spec);
  if (descriptors.is_float16()) map.set_float16(true);  // kept as float16, not converted
  SequenceParts parts;
  parts.name = "synthetic";
  parts.descriptors = std::move(descriptors);
  map.add_sequence(Sequence(std::move(parts)));
  return map;
}

LocalizerConfig tracking_localizer_config() {
  LocalizerConfig c;
  c.search = SearchConfig{};  // the constant-speed model: the tracking loop alone
  c.search.relocalization_interval = 0;
  c.search.non_match_cost = -1.0f;
  c.candidate_index = "exact";  // the shipped default is auto; these suites measure the scan
  return c;
}

std::size_t frame_distance(std::size_t a, std::size_t b, std::size_t frames, bool wrap) {
  const std::size_t d = a > b ? a - b : b - a;
  return wrap && frames > d ? std::min(d, frames - d) : d;
}

Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
  };
  return {at(0.5), at(0.95), at(0.99)};
}

double rss_mb() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1e6;
}

double peak_rss_mb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) * 1024.0 / 1e6;  // kB
  return 0;
}

bool reset_peak_rss() {
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.flush();
  return static_cast<bool>(clear);
}

void release_free_memory() { malloc_trim(0); }

}  // namespace seqloc::app
