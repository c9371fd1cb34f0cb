#include "io/descriptor_matrix.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <opencv2/core/hal/hal.hpp>

#include "io/error.hpp"

namespace seqloc {

std::string to_string(DescriptorKind kind) {
  return kind == DescriptorKind::Binary ? "binary" : "float";
}

namespace {
constexpr std::size_t kAlignment = 64;

unsigned char* allocate_zeroed(std::size_t bytes) {
  // aligned_alloc wants a size that is a multiple of the alignment.
  std::size_t padded = (bytes + kAlignment - 1) / kAlignment * kAlignment;
  if (padded == 0) padded = kAlignment;
  void* p = std::aligned_alloc(kAlignment, padded);
  if (p == nullptr)
    throw Error("descriptor matrix: out of memory allocating " + std::to_string(bytes) + " bytes");
  std::memset(p, 0, padded);
  return static_cast<unsigned char*>(p);
}
}  // namespace

void float16_to_float32(const std::uint16_t* src, float* dst, std::size_t n) {
  // cv::hal takes an int length: long rows go in pieces.
  constexpr std::size_t kPiece = std::size_t{1} << 30;
  for (std::size_t done = 0; done < n; done += kPiece) {
    const std::size_t len = std::min(kPiece, n - done);
    cv::hal::cvt16f32f(reinterpret_cast<const cv::float16_t*>(src + done), dst + done,
                       static_cast<int>(len));
  }
}

void float32_to_float16(const float* src, std::uint16_t* dst, std::size_t n) {
  constexpr std::size_t kPiece = std::size_t{1} << 30;
  for (std::size_t done = 0; done < n; done += kPiece) {
    const std::size_t len = std::min(kPiece, n - done);
    cv::hal::cvt32f16f(src + done, reinterpret_cast<cv::float16_t*>(dst + done),
                       static_cast<int>(len));
  }
}

DescriptorMatrix::DescriptorMatrix(DescriptorKind kind, std::size_t rows, std::size_t dims,
                                   bool half)
    : kind_(kind), half_(half && kind == DescriptorKind::Float), rows_(rows), dims_(dims) {
  if (dims == 0) throw Error("descriptor matrix: descriptors must have at least one dimension");
  auto* p = allocate_zeroed(rows * row_bytes());
  owned_ = std::unique_ptr<unsigned char, void (*)(void*)>(p, std::free);
  data_ = p;
}

DescriptorMatrix DescriptorMatrix::binary(std::size_t rows, std::size_t bits) {
  return DescriptorMatrix(DescriptorKind::Binary, rows, bits);
}

DescriptorMatrix DescriptorMatrix::floats(std::size_t rows, std::size_t dims) {
  return DescriptorMatrix(DescriptorKind::Float, rows, dims);
}

DescriptorMatrix DescriptorMatrix::floats16(std::size_t rows, std::size_t dims) {
  return DescriptorMatrix(DescriptorKind::Float, rows, dims, true);
}

DescriptorMatrix DescriptorMatrix::pq_codes(std::size_t rows,
                                            std::shared_ptr<const PqCodebook> codebook) {
  if (!codebook) throw Error("descriptor matrix: PQ codes without a codebook");
  DescriptorMatrix m;
  m.kind_ = DescriptorKind::Float;
  m.rows_ = rows;
  m.dims_ = codebook->dims();
  m.pq_ = std::move(codebook);
  auto* p = allocate_zeroed(rows * m.row_bytes());
  m.owned_ = std::unique_ptr<unsigned char, void (*)(void*)>(p, std::free);
  m.data_ = p;
  return m;
}

DescriptorMatrix DescriptorMatrix::wrap_pq(const std::uint8_t* data, std::size_t rows,
                                           std::shared_ptr<const PqCodebook> codebook,
                                           std::shared_ptr<const void> owner) {
  if (!codebook) throw Error("descriptor matrix: PQ codes without a codebook");
  if (data == nullptr && rows > 0) throw Error("descriptor matrix: null data to wrap");
  DescriptorMatrix m;
  m.kind_ = DescriptorKind::Float;
  m.rows_ = rows;
  m.dims_ = codebook->dims();
  m.pq_ = std::move(codebook);
  m.data_ = data;
  m.owner_ = std::move(owner);
  return m;
}

DescriptorMatrix DescriptorMatrix::pq_from_bytes(DescriptorMatrix bytes,
                                                 std::shared_ptr<const PqCodebook> codebook) {
  if (!codebook) throw Error("descriptor matrix: PQ codes without a codebook");
  const std::size_t m = codebook->subquantizers();
  if (!bytes.is_binary() || bytes.dims() != 8 * m)
    throw Error("descriptor matrix: PQ codes of " + std::to_string(m) + " bytes expected, got " +
                (bytes.is_binary() ? std::to_string(bytes.dims() / 8) + "-byte rows"
                                   : bytes.storage_name() + " values"));
  if (bytes.row_bytes() != m) {  // rows padded to 64-bit words: copy the code bytes
    DescriptorMatrix out = pq_codes(bytes.rows(), std::move(codebook));
    for (std::size_t r = 0; r < bytes.rows(); ++r)
      std::memcpy(out.mutable_pq_code(r), bytes.code(r), m);
    return out;
  }
  bytes.kind_ = DescriptorKind::Float;
  bytes.dims_ = codebook->dims();
  bytes.pq_ = std::move(codebook);
  return bytes;
}

DescriptorMatrix DescriptorMatrix::wrap_binary(const std::uint64_t* data, std::size_t rows,
                                               std::size_t bits,
                                               std::shared_ptr<const void> owner) {
  if (bits == 0) throw Error("descriptor matrix: codes must have at least one bit");
  if (data == nullptr && rows > 0) throw Error("descriptor matrix: null data to wrap");
  DescriptorMatrix m;
  m.kind_ = DescriptorKind::Binary;
  m.rows_ = rows;
  m.dims_ = bits;
  m.data_ = reinterpret_cast<const unsigned char*>(data);
  m.owner_ = std::move(owner);
  return m;
}

DescriptorMatrix DescriptorMatrix::wrap_floats(const float* data, std::size_t rows,
                                               std::size_t dims,
                                               std::shared_ptr<const void> owner) {
  if (dims == 0) throw Error("descriptor matrix: vectors must have at least one dimension");
  if (data == nullptr && rows > 0) throw Error("descriptor matrix: null data to wrap");
  DescriptorMatrix m;
  m.kind_ = DescriptorKind::Float;
  m.rows_ = rows;
  m.dims_ = dims;
  m.data_ = reinterpret_cast<const unsigned char*>(data);
  m.owner_ = std::move(owner);
  return m;
}

DescriptorMatrix DescriptorMatrix::wrap_floats16(const std::uint16_t* data, std::size_t rows,
                                                 std::size_t dims,
                                                 std::shared_ptr<const void> owner) {
  DescriptorMatrix m = wrap_floats(reinterpret_cast<const float*>(data), rows, dims,
                                   std::move(owner));
  m.half_ = true;
  return m;
}

std::string DescriptorMatrix::storage_name() const {
  return is_binary() ? "binary" : pq_ ? "pq" : half_ ? "float16" : "float32";
}

std::size_t DescriptorMatrix::row_bytes() const {
  if (pq_) return pq_->subquantizers();
  return is_binary() ? words_per_row() * sizeof(std::uint64_t)
                     : dims_ * (half_ ? sizeof(std::uint16_t) : sizeof(float));
}

void DescriptorMatrix::check_kind(DescriptorKind wanted, const char* what) const {
  if (kind_ != wanted)
    throw Error(std::string("descriptor matrix: ") + what + " on a " + to_string(kind_) +
                " matrix");
}

void DescriptorMatrix::check_row(std::size_t row) const {
  if (row >= rows_)
    throw Error("descriptor matrix: row " + std::to_string(row) + " out of range (" +
                std::to_string(rows_) + " rows)");
}

const std::uint64_t* DescriptorMatrix::code(std::size_t row) const {
  check_kind(DescriptorKind::Binary, "code()");
  check_row(row);
  return reinterpret_cast<const std::uint64_t*>(data_ + row * row_bytes());
}

const float* DescriptorMatrix::vec(std::size_t row) const {
  check_kind(DescriptorKind::Float, "vec()");
  if (half_)
    throw Error("descriptor matrix: vec() on a float16 matrix (its rows are half_vec() or "
                "row_floats(); this use of the descriptors does not read float16)");
  if (pq_)
    throw Error("descriptor matrix: vec() on a PQ matrix (its rows are pq_code() or "
                "row_floats(); this use of the descriptors does not read PQ codes)");
  check_row(row);
  return reinterpret_cast<const float*>(data_ + row * row_bytes());
}

const std::uint16_t* DescriptorMatrix::half_vec(std::size_t row) const {
  check_kind(DescriptorKind::Float, "half_vec()");
  if (!half_) throw Error("descriptor matrix: half_vec() on a " + storage_name() + " matrix");
  check_row(row);
  return reinterpret_cast<const std::uint16_t*>(data_ + row * row_bytes());
}

const std::uint8_t* DescriptorMatrix::pq_code(std::size_t row) const {
  if (!pq_) throw Error("descriptor matrix: pq_code() on a " + storage_name() + " matrix");
  check_row(row);
  return data_ + row * row_bytes();
}

std::uint8_t* DescriptorMatrix::mutable_pq_code(std::size_t row) {
  if (!owns_memory()) throw Error("descriptor matrix: cannot write a wrapped (read-only) matrix");
  return const_cast<std::uint8_t*>(pq_code(row));
}

void DescriptorMatrix::row_floats(std::size_t row, float* out) const {
  if (pq_)
    pq_->decode(pq_code(row), out);
  else if (half_)
    float16_to_float32(half_vec(row), out, dims_);
  else
    std::memcpy(out, vec(row), dims_ * sizeof(float));
}

std::uint16_t* DescriptorMatrix::mutable_half_vec(std::size_t row) {
  if (!owns_memory()) throw Error("descriptor matrix: cannot write a wrapped (read-only) matrix");
  return const_cast<std::uint16_t*>(half_vec(row));
}

std::uint64_t* DescriptorMatrix::mutable_code(std::size_t row) {
  if (!owns_memory()) throw Error("descriptor matrix: cannot write a wrapped (read-only) matrix");
  return const_cast<std::uint64_t*>(code(row));
}

float* DescriptorMatrix::mutable_vec(std::size_t row) {
  if (!owns_memory()) throw Error("descriptor matrix: cannot write a wrapped (read-only) matrix");
  return const_cast<float*>(vec(row));
}

DescriptorMatrix DescriptorMatrix::clone() const { return copy_rows(0, rows_); }

DescriptorMatrix DescriptorMatrix::copy_rows(std::size_t first, std::size_t count) const {
  if (first > rows_ || count > rows_ - first)
    throw Error("descriptor matrix: rows [" + std::to_string(first) + ", " +
                std::to_string(first + count) + ") out of range (" + std::to_string(rows_) +
                " rows)");
  if (dims_ == 0) return DescriptorMatrix();
  DescriptorMatrix out = pq_ ? pq_codes(count, pq_) : DescriptorMatrix(kind_, count, dims_, half_);
  if (count > 0) std::memcpy(out.owned_.get(), data_ + first * row_bytes(), count * row_bytes());
  return out;
}

DescriptorMatrix DescriptorMatrix::to_float16() const {
  check_kind(DescriptorKind::Float, "to_float16()");
  if (half_) return clone();
  if (dims_ == 0) return DescriptorMatrix();
  if (pq_) return to_float32().to_float16();
  constexpr float kMax = 65504.0f;  // the largest finite float16
  DescriptorMatrix out = floats16(rows_, dims_);
  for (std::size_t r = 0; r < rows_; ++r) {
    const float* v = vec(r);
    for (std::size_t d = 0; d < dims_; ++d)
      if (!(std::fabs(v[d]) <= kMax))
        throw Error("descriptor matrix: row " + std::to_string(r) + ", column " +
                    std::to_string(d) + ": " + std::to_string(v[d]) +
                    " does not fit in float16 (at most 65504 in magnitude)");
    float32_to_float16(v, out.mutable_half_vec(r), dims_);
  }
  return out;
}

DescriptorMatrix DescriptorMatrix::to_float32() const {
  check_kind(DescriptorKind::Float, "to_float32()");
  if (!half_ && !pq_) return clone();
  if (dims_ == 0) return DescriptorMatrix();
  DescriptorMatrix out = floats(rows_, dims_);
  if (pq_) {
    for (std::size_t r = 0; r < rows_; ++r) pq_->decode(pq_code(r), out.mutable_vec(r));
    return out;
  }
  if (rows_ > 0) float16_to_float32(half_vec(0), out.mutable_vec(0), rows_ * dims_);
  return out;
}

bool DescriptorMatrix::bit(std::size_t row, std::size_t b) const {
  if (b >= dims_) throw Error("descriptor matrix: bit " + std::to_string(b) + " out of range");
  return (code(row)[b / 64] >> (b % 64)) & 1u;
}

void DescriptorMatrix::set_bit(std::size_t row, std::size_t b, bool value) {
  if (b >= dims_) throw Error("descriptor matrix: bit " + std::to_string(b) + " out of range");
  std::uint64_t* w = mutable_code(row) + b / 64;
  const std::uint64_t mask = std::uint64_t{1} << (b % 64);
  *w = value ? (*w | mask) : (*w & ~mask);
}

bool same_contents(const DescriptorMatrix& a, const DescriptorMatrix& b) {
  if (a.kind() != b.kind() || a.is_float16() != b.is_float16() || a.is_pq() != b.is_pq() ||
      a.rows() != b.rows() || a.dims() != b.dims())
    return false;
  if (a.is_pq() && a.pq_codebook() != b.pq_codebook() && *a.pq_codebook() != *b.pq_codebook())
    return false;
  if (a.rows() == 0) return true;
  return std::memcmp(a.data(), b.data(), a.size_bytes()) == 0;
}

}  // namespace seqloc
