#include "features/descriptor_matrix.hpp"

#include <cstdlib>
#include <cstring>

#include "features/error.hpp"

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

DescriptorMatrix::DescriptorMatrix(DescriptorKind kind, std::size_t rows, std::size_t dims)
    : kind_(kind), rows_(rows), dims_(dims) {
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

std::size_t DescriptorMatrix::row_bytes() const {
  return is_binary() ? words_per_row() * sizeof(std::uint64_t) : dims_ * sizeof(float);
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
  check_row(row);
  return reinterpret_cast<const float*>(data_ + row * row_bytes());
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
  DescriptorMatrix out(kind_, count, dims_);
  if (count > 0) std::memcpy(out.owned_.get(), data_ + first * row_bytes(), count * row_bytes());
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
  if (a.kind() != b.kind() || a.rows() != b.rows() || a.dims() != b.dims()) return false;
  if (a.rows() == 0) return true;
  return std::memcmp(a.data(), b.data(), a.size_bytes()) == 0;
}

}  // namespace seqloc
