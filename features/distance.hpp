#pragma once
// Distance kernels between descriptors: Hamming distance of packed binary codes and the
// float distances (L2, cosine, L1) of float vectors, one query against N rows and N
// queries against M rows.
//
// Hamming kernels are chosen at run time from what the CPU offers (the project is built
// for generic x86-64, so each fast variant is compiled with a GCC target attribute and
// only called after __builtin_cpu_supports said yes). Every variant gives bit-identical
// results; `Scalar` uses no popcount instruction at all and is the reference the others
// are tested against. A variant names an instruction set, not one loop: for row lengths
// where its wide registers measured slower (192, 320-448 bits), AVX2 and AVX-512 run the
// unrolled POPCNT loop instead (numbers in distance_hamming.cpp).
//
// Codes follow DescriptorMatrix's layout (64-bit words, unused high bits of the last word
// zero); the kernels count every bit of every word, so nonzero padding would be counted.
// Rows need no particular alignment.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "io/descriptor_matrix.hpp"

namespace seqloc {

// ---------------------------------------------------------------- Hamming distance

enum class HammingKernel : std::uint8_t {
  Auto,    // the fastest available on this CPU (resolve_hamming_kernel tells which)
  Scalar,  // plain C++, a bit-trick popcount: runs everywhere, the test oracle
  Popcnt,  // the POPCNT instruction on 64-bit words
  Avx2,    // AVX2, nibble-table (pshufb) popcount of 256-bit blocks
  Avx512,  // AVX-512F + VPOPCNTDQ
};

std::string to_string(HammingKernel kernel);
// "auto", "scalar", "popcnt", "avx2", "avx512"; throws seqloc::Error on anything else.
HammingKernel parse_hamming_kernel(const std::string& name);

// Whether this CPU (and OS) can run the kernel. Auto and Scalar are always available.
bool hamming_kernel_available(HammingKernel kernel);
// Every concrete kernel (never Auto) this CPU can run, slowest first.
std::vector<HammingKernel> available_hamming_kernels();
// Auto -> the concrete kernel it stands for; a concrete kernel -> itself when available,
// else throws seqloc::Error (a forced kernel never falls back silently).
HammingKernel resolve_hamming_kernel(HammingKernel kernel);

// Distances between N queries and M rows, row-major: element (q, r) is query q vs row r.
using HammingMatrix = Eigen::Matrix<std::uint32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// popcount(a XOR b) over `words` 64-bit words.
std::uint32_t hamming_distance(const std::uint64_t* a, const std::uint64_t* b, std::size_t words,
                               HammingKernel kernel = HammingKernel::Auto);

// One query against `rows` contiguous codes of `words` words each: out[r] = d(query, row r).
// `out` holds `rows` values. rows == 0 is allowed (nothing is written); words must be > 0.
void hamming_one_to_many(const std::uint64_t* query, const std::uint64_t* codes, std::size_t rows,
                         std::size_t words, std::uint32_t* out,
                         HammingKernel kernel = HammingKernel::Auto);

// The same on a binary DescriptorMatrix; `query` has refs.words_per_row() words.
// Throws seqloc::Error when refs is not binary.
void hamming_one_to_many(const std::uint64_t* query, const DescriptorMatrix& refs,
                         std::uint32_t* out, HammingKernel kernel = HammingKernel::Auto);
std::vector<std::uint32_t> hamming_one_to_many(const std::uint64_t* query,
                                               const DescriptorMatrix& refs,
                                               HammingKernel kernel = HammingKernel::Auto);

// Every query row against every reference row (queries.rows() x refs.rows()). Both must be
// binary with the same number of bits (checked, throws seqloc::Error).
HammingMatrix hamming_many_to_many(const DescriptorMatrix& queries, const DescriptorMatrix& refs,
                                   HammingKernel kernel = HammingKernel::Auto);

// ---------------------------------------------------------------- float distances

enum class FloatMetric : std::uint8_t {
  L2,      // Euclidean distance sqrt(sum (a - b)^2) - NOT squared
  Cosine,  // 1 - a.b / (|a| |b|), in [0, 2]; 1 when either vector is all zeros
  L1,      // sum |a - b| (the sum of absolute differences of SeqSLAM)
};

std::string to_string(FloatMetric metric);
// "l2", "cosine", "l1" (also "sad" for L1); throws seqloc::Error on anything else.
FloatMetric parse_float_metric(const std::string& name);

// Distances between N query vectors and M reference vectors, row-major.
using FloatDistanceMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

float float_distance(const float* a, const float* b, std::size_t dims, FloatMetric metric);
// `a` (m.dims() floats) against row `row` of a float matrix of either storage: a float16 row
// is decoded to float32 first (DescriptorMatrix::row_floats), then costed as above, so the
// answer is float_distance(a, decoded row) exactly.
float float_distance(const float* a, const DescriptorMatrix& m, std::size_t row,
                     FloatMetric metric);

// Row `row` of a float matrix as float32: the row itself (float32 storage) or its decoded
// copy in `buffer` (float16, PQ), valid until `buffer` changes.
inline const float* float_row(const DescriptorMatrix& m, std::size_t row,
                              std::vector<float>& buffer) {
  if (m.is_float32()) return m.vec(row);
  buffer.resize(m.dims());
  m.row_floats(row, buffer.data());
  return buffer.data();
}

// One query (refs.dims() floats) against every row: out[r], out holds refs.rows() values.
// Computed row by row (no matrix-product shortcut), so L2 of identical vectors is exactly 0.
// float16 rows are decoded in blocks (of about 256 KB) and costed as float32: the same
// answers as the scan of refs.to_float32(). PQ rows are costed through a PqDistanceTable
// (features/pq.hpp): the decoded rows' distances within float rounding, without decoding.
// Throws seqloc::Error when refs is not a float matrix.
void float_one_to_many(const float* query, const DescriptorMatrix& refs, float* out,
                       FloatMetric metric);
std::vector<float> float_one_to_many(const float* query, const DescriptorMatrix& refs,
                                     FloatMetric metric);

// Every query row against every reference row. L2 and cosine go through one matrix product
// (|q|^2 + |r|^2 - 2 q.r, squared distances below 0 from rounding clamped to 0), which is
// the fast way for many queries but loses precision for nearly equal vectors: an L2 of
// about sqrt(1e-7) * |q| may come out where the exact answer is 0. L1 has no product form
// and is computed row by row. Shapes are checked (throws seqloc::Error). A float16 side is
// decoded to a float32 copy first (this is the many-queries tool of evaluations, not the
// per-query path).
FloatDistanceMatrix float_many_to_many(const DescriptorMatrix& queries,
                                       const DescriptorMatrix& refs, FloatMetric metric);

}  // namespace seqloc
