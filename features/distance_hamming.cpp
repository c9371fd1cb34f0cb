// Hamming kernels and their run-time dispatch. Each fast kernel carries a GCC target
// attribute (the project's flags are generic x86-64) and is only ever reached through
// kernel_for(), which checks the CPU first. Nothing here may be inlined into generic code.
//
// GCC 12's AVX-512 headers set "undefined" registers by self-assignment and then warn about
// them when inlined (GCC bug 105593); the warnings point into the header, so only the
// header's lines are exempted here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <algorithm>

#include "features/distance.hpp"
#include "io/error.hpp"

namespace seqloc {
namespace {

using RowsKernel = void (*)(const std::uint64_t* query, const std::uint64_t* codes,
                            std::size_t rows, std::size_t words, std::uint32_t* out);

// ------------------------------------------------------------------ scalar reference

// The classic SWAR popcount: no popcount instruction, so it runs on any x86-64.
inline std::uint32_t popcount_swar(std::uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ULL);
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
  return static_cast<std::uint32_t>((x * 0x0101010101010101ULL) >> 56);
}

void scalar_rows(const std::uint64_t* query, const std::uint64_t* codes, std::size_t rows,
                 std::size_t words, std::uint32_t* out) {
  for (std::size_t r = 0; r < rows; ++r) {
    const std::uint64_t* code = codes + r * words;
    std::uint32_t sum = 0;
    for (std::size_t w = 0; w < words; ++w) sum += popcount_swar(query[w] ^ code[w]);
    out[r] = sum;
  }
}

// ------------------------------------------------------------------ POPCNT

// W > 0: the word count is a compile-time constant (the loop unrolls, the query stays in
// registers); W == 0: any word count.
template <std::size_t W>
__attribute__((target("popcnt"))) void popcnt_rows(const std::uint64_t* query,
                                                   const std::uint64_t* codes, std::size_t rows,
                                                   std::size_t words, std::uint32_t* out) {
  const std::size_t n = W > 0 ? W : words;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::uint64_t* code = codes + r * n;
    std::uint64_t sum = 0;
    for (std::size_t w = 0; w < n; ++w) sum += __builtin_popcountll(query[w] ^ code[w]);
    out[r] = static_cast<std::uint32_t>(sum);
  }
}

// ------------------------------------------------------------------ AVX2

// Per-byte popcount of a 256-bit block by two 16-entry table look-ups (one per nibble).
__attribute__((target("avx2"))) inline __m256i popcount_bytes_avx2(__m256i x) {
  const __m256i table = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4,  //
                                         0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
  const __m256i low_nibbles = _mm256_set1_epi8(0x0F);
  const __m256i lo = _mm256_and_si256(x, low_nibbles);
  const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(x, 4), low_nibbles);
  return _mm256_add_epi8(_mm256_shuffle_epi8(table, lo), _mm256_shuffle_epi8(table, hi));
}

// Popcount of a 256-bit block as four 64-bit partial sums.
__attribute__((target("avx2"))) inline __m256i popcount_qwords_avx2(__m256i x) {
  return _mm256_sad_epu8(popcount_bytes_avx2(x), _mm256_setzero_si256());
}

__attribute__((target("avx2"))) inline __m256i xor_popcount_avx2(const std::uint64_t* code,
                                                                 __m256i q) {
  const __m256i c = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(code));
  return popcount_qwords_avx2(_mm256_xor_si256(c, q));
}

// 256-bit codes: four rows per step; their four partial sums are transposed and added with
// shuffles, so no row pays a horizontal sum of its own.
__attribute__((target("avx2,popcnt"))) void avx2_rows_256(const std::uint64_t* query,
                                                          const std::uint64_t* codes,
                                                          std::size_t rows, std::size_t,
                                                          std::uint32_t* out) {
  const __m256i q = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(query));
  std::size_t r = 0;
  for (; r + 4 <= rows; r += 4) {
    const __m256i s0 = xor_popcount_avx2(codes + r * 4, q);
    const __m256i s1 = xor_popcount_avx2(codes + r * 4 + 4, q);
    const __m256i s2 = xor_popcount_avx2(codes + r * 4 + 8, q);
    const __m256i s3 = xor_popcount_avx2(codes + r * 4 + 12, q);
    // Each qword of s_k is below 2^32: pack rows 0/1 and 2/3 into 32-bit halves.
    const __m256i t01 = _mm256_or_si256(s0, _mm256_slli_epi64(s1, 32));
    const __m256i t23 = _mm256_or_si256(s2, _mm256_slli_epi64(s3, 32));
    const __m256i u =
        _mm256_add_epi32(_mm256_unpacklo_epi64(t01, t23), _mm256_unpackhi_epi64(t01, t23));
    const __m128i v = _mm_add_epi32(_mm256_castsi256_si128(u), _mm256_extracti128_si256(u, 1));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + r), v);
  }
  for (; r < rows; ++r) {
    const std::uint64_t* code = codes + r * 4;
    out[r] = static_cast<std::uint32_t>(
        __builtin_popcountll(query[0] ^ code[0]) + __builtin_popcountll(query[1] ^ code[1]) +
        __builtin_popcountll(query[2] ^ code[2]) + __builtin_popcountll(query[3] ^ code[3]));
  }
}

__attribute__((target("avx2,popcnt"))) void avx2_rows(const std::uint64_t* query,
                                                      const std::uint64_t* codes, std::size_t rows,
                                                      std::size_t words, std::uint32_t* out) {
  const std::size_t blocks = words / 4;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::uint64_t* code = codes + r * words;
    __m256i acc = _mm256_setzero_si256();
    for (std::size_t b = 0; b < blocks; ++b) {
      const __m256i x =
          _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(query) + b),
                           _mm256_loadu_si256(reinterpret_cast<const __m256i*>(code) + b));
      acc = _mm256_add_epi64(acc, popcount_qwords_avx2(x));
    }
    const __m128i half =
        _mm_add_epi64(_mm256_castsi256_si128(acc), _mm256_extracti128_si256(acc, 1));
    std::uint64_t sum = static_cast<std::uint64_t>(_mm_cvtsi128_si64(half)) +
                        static_cast<std::uint64_t>(_mm_extract_epi64(half, 1));
    for (std::size_t w = blocks * 4; w < words; ++w)
      sum += static_cast<std::uint64_t>(__builtin_popcountll(query[w] ^ code[w]));
    out[r] = static_cast<std::uint32_t>(sum);
  }
}

// ------------------------------------------------------------------ AVX-512 (VPOPCNTDQ)

#define SEQLOC_AVX512_TARGET __attribute__((target("avx512f,avx512vl,avx512vpopcntdq,popcnt")))

SEQLOC_AVX512_TARGET inline __m512i xor_popcount_avx512(const std::uint64_t* code, __m512i q) {
  return _mm512_popcnt_epi64(_mm512_xor_si512(_mm512_loadu_si512(code), q));
}

// 64-bit codes: eight rows per 512-bit load.
SEQLOC_AVX512_TARGET void avx512_rows_64(const std::uint64_t* query, const std::uint64_t* codes,
                                         std::size_t rows, std::size_t, std::uint32_t* out) {
  const __m512i q = _mm512_set1_epi64(static_cast<long long>(query[0]));
  std::size_t r = 0;
  for (; r + 8 <= rows; r += 8) {
    const __m512i c = _mm512_loadu_si512(codes + r);
    const __m512i p = _mm512_popcnt_epi64(_mm512_xor_si512(c, q));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + r), _mm512_cvtepi64_epi32(p));
  }
  for (; r < rows; ++r)
    out[r] = static_cast<std::uint32_t>(__builtin_popcountll(query[0] ^ codes[r]));
}

// 128-bit codes: four rows per 512-bit load, eight rows per step.
SEQLOC_AVX512_TARGET void avx512_rows_128(const std::uint64_t* query, const std::uint64_t* codes,
                                          std::size_t rows, std::size_t, std::uint32_t* out) {
  const __m512i q =
      _mm512_broadcast_i32x4(_mm_loadu_si128(reinterpret_cast<const __m128i*>(query)));
  // Row k's count ends up in the low dword of 128-bit lane k (k < 4: first vector).
  const __m512i order = _mm512_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28, 0, 0, 0, 0, 0, 0, 0, 0);
  std::size_t r = 0;
  for (; r + 8 <= rows; r += 8) {
    const __m512i p0 = xor_popcount_avx512(codes + r * 2, q);
    const __m512i p1 = xor_popcount_avx512(codes + r * 2 + 8, q);
    const __m512i s0 = _mm512_add_epi64(p0, _mm512_shuffle_epi32(p0, _MM_PERM_BADC));
    const __m512i s1 = _mm512_add_epi64(p1, _mm512_shuffle_epi32(p1, _MM_PERM_BADC));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + r),
                        _mm512_castsi512_si256(_mm512_permutex2var_epi32(s0, order, s1)));
  }
  for (; r < rows; ++r) {
    const std::uint64_t* code = codes + r * 2;
    out[r] = static_cast<std::uint32_t>(__builtin_popcountll(query[0] ^ code[0]) +
                                        __builtin_popcountll(query[1] ^ code[1]));
  }
}

// 256-bit codes: eight rows (four 512-bit loads) per step, partial sums transposed and
// added with shuffles as in the AVX2 kernel.
SEQLOC_AVX512_TARGET void avx512_rows_256(const std::uint64_t* query, const std::uint64_t* codes,
                                          std::size_t rows, std::size_t, std::uint32_t* out) {
  const __m512i q =
      _mm512_broadcast_i64x4(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(query)));
  // After the adds below, dwords 0..3 hold rows 0, 2, 4, 6 and dwords 8..11 rows 1, 3, 5, 7.
  const __m512i order = _mm512_setr_epi32(0, 8, 1, 9, 2, 10, 3, 11, 0, 0, 0, 0, 0, 0, 0, 0);
  std::size_t r = 0;
  for (; r + 8 <= rows; r += 8) {
    // p_k: rows r + 2k and r + 2k + 1, four qword counts each.
    const __m512i p0 = xor_popcount_avx512(codes + r * 4, q);
    const __m512i p1 = xor_popcount_avx512(codes + r * 4 + 8, q);
    const __m512i p2 = xor_popcount_avx512(codes + r * 4 + 16, q);
    const __m512i p3 = xor_popcount_avx512(codes + r * 4 + 24, q);
    const __m512i t0 = _mm512_or_si512(p0, _mm512_slli_epi64(p1, 32));
    const __m512i t1 = _mm512_or_si512(p2, _mm512_slli_epi64(p3, 32));
    const __m512i u =
        _mm512_add_epi32(_mm512_unpacklo_epi64(t0, t1), _mm512_unpackhi_epi64(t0, t1));
    const __m512i v = _mm512_add_epi32(u, _mm512_shuffle_i64x2(u, u, _MM_SHUFFLE(2, 3, 0, 1)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + r),
                        _mm512_castsi512_si256(_mm512_permutexvar_epi32(order, v)));
  }
  for (; r < rows; ++r) {
    const std::uint64_t* code = codes + r * 4;
    out[r] = static_cast<std::uint32_t>(
        __builtin_popcountll(query[0] ^ code[0]) + __builtin_popcountll(query[1] ^ code[1]) +
        __builtin_popcountll(query[2] ^ code[2]) + __builtin_popcountll(query[3] ^ code[3]));
  }
}

// Any length: 512-bit blocks, then one 256-bit block, then single words. Masked loads for
// the tail were measured 3-5x slower than this on references in DRAM (AMD Zen 5).
SEQLOC_AVX512_TARGET void avx512_rows(const std::uint64_t* query, const std::uint64_t* codes,
                                      std::size_t rows, std::size_t words, std::uint32_t* out) {
  const std::size_t blocks = words / 8;
  const bool half = words % 8 >= 4;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::uint64_t* code = codes + r * words;
    __m512i acc = _mm512_setzero_si512();
    for (std::size_t b = 0; b < blocks; ++b)
      acc = _mm512_add_epi64(acc,
                             xor_popcount_avx512(code + b * 8, _mm512_loadu_si512(query + b * 8)));
    std::size_t w = blocks * 8;
    if (half) {
      const __m256i x =
          _mm256_xor_si256(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(query + w)),
                           _mm256_loadu_si256(reinterpret_cast<const __m256i*>(code + w)));
      acc = _mm512_add_epi64(acc, _mm512_castsi256_si512(_mm256_popcnt_epi64(x)));
      w += 4;
    }
    std::uint64_t sum = static_cast<std::uint64_t>(_mm512_reduce_add_epi64(acc));
    for (; w < words; ++w)
      sum += static_cast<std::uint64_t>(__builtin_popcountll(query[w] ^ code[w]));
    out[r] = static_cast<std::uint32_t>(sum);
  }
}

#undef SEQLOC_AVX512_TARGET

// ------------------------------------------------------------------ dispatch

bool cpu_has_popcnt() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("popcnt");
}
bool cpu_has_avx2() { return cpu_has_popcnt() && __builtin_cpu_supports("avx2"); }
bool cpu_has_avx512() {
  return cpu_has_popcnt() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vpopcntdq");
}

RowsKernel popcnt_for(std::size_t words) {
  switch (words) {
    case 1:
      return popcnt_rows<1>;
    case 2:
      return popcnt_rows<2>;
    case 3:
      return popcnt_rows<3>;
    case 4:
      return popcnt_rows<4>;
    case 5:
      return popcnt_rows<5>;
    case 6:
      return popcnt_rows<6>;
    case 7:
      return popcnt_rows<7>;
    case 8:
      return popcnt_rows<8>;
    default:
      return popcnt_rows<0>;
  }
}

// Each variant names an instruction set; within it the code for each row length is the one
// that measured fastest, which for short odd lengths is plain POPCNT on unrolled words.
// Measured on this machine (AMD Zen 5, one query, GB/s of references scanned, best of 7,
// references in L2 / L3 / DRAM):
//   64 bits:   POPCNT 12 / 9 / 12,   AVX-512 8-rows-per-load 73 / 43 / 16
//   128 bits:  POPCNT 12 / 12 / 15,  AVX-512 4-rows-per-load 99 / 50 / 18
//   256 bits:  POPCNT any-length 10 / 8 / 12, unrolled 15 / 14 / 15; AVX2 any-length 11 / 11
//              / 15, four-row transpose 32 / 23 / 16; AVX-512 any-length 10 / 8 / 15,
//              eight-row transpose 108 / 65 / 18 - hence the 256-bit specialisations
//   192, 320-448 bits: unrolled POPCNT 16-21 / 13-21 / 16-20 beats AVX2 and AVX-512 (<= 15)
//   1386 bits: POPCNT 11 / 19 / 12, AVX2 17 / 38 / 22, AVX-512 22 / 45 / 19
//   4096 bits: POPCNT 12 / 14 / 19, AVX2 29 / 36 / 28, AVX-512 56 / 63 / 18
RowsKernel kernel_for(HammingKernel kernel, std::size_t words) {
  switch (resolve_hamming_kernel(kernel)) {
    case HammingKernel::Scalar:
      return scalar_rows;
    case HammingKernel::Popcnt:
      return popcnt_for(words);
    case HammingKernel::Avx2:
      if (words == 4) return avx2_rows_256;
      return words < 8 ? popcnt_for(words) : avx2_rows;
    case HammingKernel::Avx512:
      if (words == 1) return avx512_rows_64;
      if (words == 2) return avx512_rows_128;
      if (words == 4) return avx512_rows_256;
      return words < 8 ? popcnt_for(words) : avx512_rows;
    case HammingKernel::Auto:
      break;
  }
  throw Error("hamming: unresolved kernel");
}

void check_words(std::size_t words) {
  if (words == 0) throw Error("hamming: codes must have at least one 64-bit word");
}

}  // namespace

std::string to_string(HammingKernel kernel) {
  switch (kernel) {
    case HammingKernel::Auto:
      return "auto";
    case HammingKernel::Scalar:
      return "scalar";
    case HammingKernel::Popcnt:
      return "popcnt";
    case HammingKernel::Avx2:
      return "avx2";
    case HammingKernel::Avx512:
      return "avx512";
  }
  return "unknown";
}

HammingKernel parse_hamming_kernel(const std::string& name) {
  for (HammingKernel k : {HammingKernel::Auto, HammingKernel::Scalar, HammingKernel::Popcnt,
                          HammingKernel::Avx2, HammingKernel::Avx512})
    if (name == to_string(k)) return k;
  throw Error("hamming kernel: '" + name + "' is not one of auto, scalar, popcnt, avx2, avx512");
}

bool hamming_kernel_available(HammingKernel kernel) {
  static const bool popcnt = cpu_has_popcnt();
  static const bool avx2 = cpu_has_avx2();
  static const bool avx512 = cpu_has_avx512();
  switch (kernel) {
    case HammingKernel::Auto:
    case HammingKernel::Scalar:
      return true;
    case HammingKernel::Popcnt:
      return popcnt;
    case HammingKernel::Avx2:
      return avx2;
    case HammingKernel::Avx512:
      return avx512;
  }
  return false;
}

std::vector<HammingKernel> available_hamming_kernels() {
  std::vector<HammingKernel> kernels;
  for (HammingKernel k :
       {HammingKernel::Scalar, HammingKernel::Popcnt, HammingKernel::Avx2, HammingKernel::Avx512})
    if (hamming_kernel_available(k)) kernels.push_back(k);
  return kernels;
}

HammingKernel resolve_hamming_kernel(HammingKernel kernel) {
  if (kernel == HammingKernel::Auto) {
    static const HammingKernel best = available_hamming_kernels().back();
    return best;
  }
  if (!hamming_kernel_available(kernel))
    throw Error("hamming kernel '" + to_string(kernel) + "' is not supported by this CPU");
  return kernel;
}

std::uint32_t hamming_distance(const std::uint64_t* a, const std::uint64_t* b, std::size_t words,
                               HammingKernel kernel) {
  check_words(words);
  std::uint32_t d = 0;
  kernel_for(kernel, words)(a, b, 1, words, &d);
  return d;
}

void hamming_one_to_many(const std::uint64_t* query, const std::uint64_t* codes, std::size_t rows,
                         std::size_t words, std::uint32_t* out, HammingKernel kernel) {
  check_words(words);
  RowsKernel run = kernel_for(kernel, words);
  if (rows > 0) run(query, codes, rows, words, out);
}

void hamming_one_to_many(const std::uint64_t* query, const DescriptorMatrix& refs,
                         std::uint32_t* out, HammingKernel kernel) {
  if (!refs.is_binary())
    throw Error("hamming: the reference matrix holds " + to_string(refs.kind()) +
                " descriptors, expected binary codes");
  hamming_one_to_many(query, static_cast<const std::uint64_t*>(refs.data()), refs.rows(),
                      refs.words_per_row(), out, kernel);
}

std::vector<std::uint32_t> hamming_one_to_many(const std::uint64_t* query,
                                               const DescriptorMatrix& refs, HammingKernel kernel) {
  std::vector<std::uint32_t> out(refs.rows());
  hamming_one_to_many(query, refs, out.data(), kernel);
  return out;
}

HammingMatrix hamming_many_to_many(const DescriptorMatrix& queries, const DescriptorMatrix& refs,
                                   HammingKernel kernel) {
  if (!queries.is_binary() || !refs.is_binary())
    throw Error("hamming: both matrices must hold binary codes (queries: " +
                to_string(queries.kind()) + ", references: " + to_string(refs.kind()) + ")");
  if (queries.dims() != refs.dims())
    throw Error("hamming: queries have " + std::to_string(queries.dims()) + " bits, references " +
                std::to_string(refs.dims()));
  const std::size_t words = refs.words_per_row();
  const RowsKernel run = kernel_for(kernel, words);
  HammingMatrix out(static_cast<Eigen::Index>(queries.rows()),
                    static_cast<Eigen::Index>(refs.rows()));
  const auto* q = static_cast<const std::uint64_t*>(queries.data());
  const auto* r = static_cast<const std::uint64_t*>(refs.data());
  // Blocks of references small enough to stay in L2 while every query passes over them.
  const std::size_t block = std::max<std::size_t>(64, (256 * 1024) / (words * 8));
  for (std::size_t first = 0; first < refs.rows(); first += block) {
    const std::size_t count = std::min(block, refs.rows() - first);
    for (std::size_t i = 0; i < queries.rows(); ++i)
      run(q + i * words, r + first * words, count, words, out.data() + i * refs.rows() + first);
  }
  return out;
}

}  // namespace seqloc
