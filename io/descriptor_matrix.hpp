#pragma once
// The descriptor matrix: N descriptors of one kind, one row each, row-major and
// contiguous (no padding between rows), the first row 64-byte aligned when owned.
//
// Binary rows are codes of `dims()` bits packed into ceil(bits/64) 64-bit words:
// bit k of a code is bit (k % 64) of word (k / 64), least significant first. On a
// little-endian machine that is byte k/8, bit k%8 - the layout of a uint8 .npy file
// of packed codes - so such a file can be wrapped without copying when its row
// length is a multiple of 8 bytes. Unused high bits of the last word are zero.
//
// Float rows are `dims()` float32 values, or - in a float16 matrix (is_float16(), a map
// stored compactly, `seqloc build-map --float16`) - `dims()` IEEE binary16 values, half the
// bytes. A float16 matrix is a float matrix (kind() Float, same dims): its rows are read
// through half_vec() or decoded to float32 by row_floats(); vec() refuses it, so code that
// has not been taught float16 fails with a message instead of reading garbage.
//
// A PQ matrix (is_pq(), a map stored as product-quantizer codes, `seqloc build-map --pq M`)
// is a float matrix too: each row is M bytes, the indices of its blocks' centroids in a
// codebook the matrix shares (io/pq_codebook.hpp). Its rows are read through pq_code(),
// decoded by row_floats(), or costed against a query without decoding (features/pq.hpp);
// vec() and half_vec() refuse it.
//
// A matrix either owns its memory or wraps memory it does not own (a memory-mapped
// file); `owner` keeps that memory alive for as long as the matrix exists. Matrices
// are move-only: copying descriptors of a large map by accident is never cheap, so
// a deep copy is explicit (`clone()`).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "io/pq_codebook.hpp"

namespace seqloc {

enum class DescriptorKind : std::uint8_t { Binary, Float };

std::string to_string(DescriptorKind kind);

class DescriptorMatrix {
 public:
  DescriptorMatrix() = default;
  DescriptorMatrix(DescriptorMatrix&&) noexcept = default;
  DescriptorMatrix& operator=(DescriptorMatrix&&) noexcept = default;
  DescriptorMatrix(const DescriptorMatrix&) = delete;
  DescriptorMatrix& operator=(const DescriptorMatrix&) = delete;

  // Owning, zero-filled.
  static DescriptorMatrix binary(std::size_t rows, std::size_t bits);
  static DescriptorMatrix floats(std::size_t rows, std::size_t dims);
  static DescriptorMatrix floats16(std::size_t rows, std::size_t dims);
  // Owning, zero codes, of `codebook`'s vectors (codebook must not be null).
  static DescriptorMatrix pq_codes(std::size_t rows, std::shared_ptr<const PqCodebook> codebook);

  // Non-owning views. `data` must stay valid while `owner` lives (owner may be null
  // when the caller guarantees the lifetime). Binary rows must follow the layout above.
  static DescriptorMatrix wrap_binary(const std::uint64_t* data, std::size_t rows, std::size_t bits,
                                      std::shared_ptr<const void> owner);
  static DescriptorMatrix wrap_floats(const float* data, std::size_t rows, std::size_t dims,
                                      std::shared_ptr<const void> owner);
  static DescriptorMatrix wrap_floats16(const std::uint16_t* data, std::size_t rows,
                                        std::size_t dims, std::shared_ptr<const void> owner);
  static DescriptorMatrix wrap_pq(const std::uint8_t* data, std::size_t rows,
                                  std::shared_ptr<const PqCodebook> codebook,
                                  std::shared_ptr<const void> owner);
  // The bytes of a binary matrix of 8 * M-bit rows (PQ codes as a uint8 .npy file reads)
  // as PQ codes of `codebook`: the same memory when rows have no padding (M a multiple of
  // 8), else a copy. Throws when the row length is not the codebook's M bytes.
  static DescriptorMatrix pq_from_bytes(DescriptorMatrix bytes,
                                        std::shared_ptr<const PqCodebook> codebook);

  DescriptorKind kind() const { return kind_; }
  bool is_binary() const { return kind_ == DescriptorKind::Binary; }
  // Float rows stored as float16.
  bool is_float16() const { return half_; }
  // Float rows stored as PQ codes.
  bool is_pq() const { return pq_ != nullptr; }
  // Float rows stored as float32 values (vec() reads them).
  bool is_float32() const { return kind_ == DescriptorKind::Float && !half_ && !pq_; }
  // The codebook of a PQ matrix (null otherwise).
  const std::shared_ptr<const PqCodebook>& pq_codebook() const { return pq_; }
  // "binary", "float32", "float16" or "pq": how the rows are stored.
  std::string storage_name() const;
  std::size_t rows() const { return rows_; }
  // Bits for binary codes, floats for float vectors.
  std::size_t dims() const { return dims_; }
  bool empty() const { return rows_ == 0; }
  // 64-bit words per binary row (0 for float matrices).
  std::size_t words_per_row() const { return is_binary() ? (dims_ + 63) / 64 : 0; }
  std::size_t row_bytes() const;
  std::size_t size_bytes() const { return rows_ * row_bytes(); }
  bool owns_memory() const { return owned_ != nullptr; }

  // Row accessors; the kind must match (checked, throws seqloc::Error).
  const std::uint64_t* code(std::size_t row) const;
  const float* vec(std::size_t row) const;          // float32 matrices only
  const std::uint16_t* half_vec(std::size_t row) const;  // float16 matrices only
  const std::uint8_t* pq_code(std::size_t row) const;    // PQ matrices only
  // Row `row` of a float matrix of any storage as dims() float32 values into `out` (a PQ
  // row: its centroids).
  void row_floats(std::size_t row, float* out) const;
  // Writable rows exist only for owned matrices (checked).
  std::uint64_t* mutable_code(std::size_t row);
  float* mutable_vec(std::size_t row);
  std::uint16_t* mutable_half_vec(std::size_t row);
  std::uint8_t* mutable_pq_code(std::size_t row);

  const void* data() const { return data_; }

  DescriptorMatrix clone() const;
  // Rows [first, first + count) as a new owned matrix.
  DescriptorMatrix copy_rows(std::size_t first, std::size_t count) const;
  // A float matrix as a new owned float16 / float32 one (rounded to nearest even /
  // exact; PQ codes are decoded); the same storage gives a clone. Throws for binary codes,
  // and - to_float16 -
  // for a value beyond float16's range (65504), naming the row and column.
  DescriptorMatrix to_float16() const;
  DescriptorMatrix to_float32() const;

  // Binary codes only: bit `bit` of row `row`.
  bool bit(std::size_t row, std::size_t bit) const;
  void set_bit(std::size_t row, std::size_t bit, bool value);

 private:
  DescriptorMatrix(DescriptorKind kind, std::size_t rows, std::size_t dims, bool half = false);
  void check_kind(DescriptorKind wanted, const char* what) const;
  void check_row(std::size_t row) const;

  DescriptorKind kind_ = DescriptorKind::Float;
  bool half_ = false;
  std::size_t rows_ = 0;
  std::size_t dims_ = 0;
  const unsigned char* data_ = nullptr;
  std::unique_ptr<unsigned char, void (*)(void*)> owned_{nullptr, nullptr};
  std::shared_ptr<const void> owner_;
  std::shared_ptr<const PqCodebook> pq_;
};

// Two matrices hold the same numbers (kind, storage, shape, every row and - PQ - equal
// codebooks).
bool same_contents(const DescriptorMatrix& a, const DescriptorMatrix& b);

// float16 <-> float32 of `n` values (OpenCV's cv::hal conversions, dispatched to F16C where
// the CPU has it; round to nearest even). float32_to_float16 does not check the range:
// beyond +-65504 gives +-Inf.
void float16_to_float32(const std::uint16_t* src, float* dst, std::size_t n);
void float32_to_float16(const float* src, std::uint16_t* dst, std::size_t n);

}  // namespace seqloc
