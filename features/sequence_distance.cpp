#include "features/sequence_distance.hpp"

#include <algorithm>
#include <cstring>
#include <string>

#include "io/error.hpp"

namespace seqloc {
namespace {

void check_inputs(const DescriptorMatrix& codes, std::size_t length, const char* role) {
  if (!codes.is_binary())
    throw Error(std::string("sequence distance: the ") + role + " matrix holds " +
                to_string(codes.kind()) + " descriptors, expected binary codes");
  if (length == 0) throw Error("sequence distance: the sequence length must be at least 1");
}

// ORs `bits` bits of `code` into `out` starting at bit `offset`. Relies on the unused high
// bits of code's last word being zero (the DescriptorMatrix layout).
void append_bits(std::uint64_t* out, std::size_t out_words, std::size_t offset,
                 const std::uint64_t* code, std::size_t bits) {
  const std::size_t words = (bits + 63) / 64;
  const unsigned shift = static_cast<unsigned>(offset % 64);
  std::uint64_t* dst = out + offset / 64;
  if (shift == 0) {
    std::memcpy(dst, code, words * sizeof(std::uint64_t));
    return;
  }
  const std::uint64_t* end = out + out_words;
  for (std::size_t w = 0; w < words; ++w) {
    dst[w] |= code[w] << shift;
    if (dst + w + 1 < end) dst[w + 1] |= code[w] >> (64 - shift);
  }
}

}  // namespace

DescriptorMatrix concatenate_sequences(const DescriptorMatrix& codes, std::size_t length) {
  check_inputs(codes, length, "code");
  const std::size_t bits = codes.dims();
  const std::size_t rows = codes.rows() >= length ? codes.rows() - length + 1 : 0;
  DescriptorMatrix out = DescriptorMatrix::binary(rows, bits * length);
  const std::size_t out_words = out.words_per_row();
  for (std::size_t k = 0; k < rows; ++k) {
    std::uint64_t* dst = out.mutable_code(k);
    for (std::size_t f = 0; f < length; ++f)
      append_bits(dst, out_words, f * bits, codes.code(k + f), bits);
  }
  return out;
}

SequenceDistanceStream::SequenceDistanceStream(const DescriptorMatrix& reference,
                                               std::size_t length, HammingKernel kernel)
    : reference_(&reference),
      length_(length),
      refs_(reference.rows()),
      kernel_(resolve_hamming_kernel(kernel)) {
  check_inputs(reference, length, "reference");
  ring_.assign((length_ + 1) * refs_, 0);
  sums_.assign(refs_, 0);
  next_.assign(refs_, 0);
  out_.assign(refs_, kInvalidSequenceDistance);
}

const std::vector<std::uint32_t>& SequenceDistanceStream::push(const std::uint64_t* query) {
  const std::size_t n = refs_;
  const std::size_t i = frames_;
  const std::size_t slots = length_ + 1;
  std::uint32_t* d = ring_.data() + (i % slots) * n;
  hamming_one_to_many(query, *reference_, d, kernel_);

  // next[j] = sums[j-1] + d(i, j) - d(i-L, j-L), the last term only where it exists.
  std::uint32_t* next = next_.data();
  const std::uint32_t* prev = sums_.data();
  const std::size_t head = std::min(n, length_);  // j < L: nothing leaves the window
  if (n > 0) next[0] = d[0];
  for (std::size_t j = 1; j < head; ++j) next[j] = prev[j - 1] + d[j];
  if (i >= length_) {
    const std::uint32_t* old = ring_.data() + ((i - length_) % slots) * n;
    for (std::size_t j = head; j < n; ++j) next[j] = prev[j - 1] + d[j] - old[j - length_];
  } else {
    for (std::size_t j = head; j < n; ++j) next[j] = prev[j - 1] + d[j];
  }
  sums_.swap(next_);

  // Cells with j < L-1 stay invalid for ever; the rest once L query frames exist.
  if (i + 1 >= length_ && n + 1 > length_)
    std::copy(sums_.begin() + static_cast<std::ptrdiff_t>(length_ - 1), sums_.end(),
              out_.begin() + static_cast<std::ptrdiff_t>(length_ - 1));
  ++frames_;
  return out_;
}

const std::uint32_t* SequenceDistanceStream::frame_distances() const {
  if (frames_ == 0) return nullptr;
  return ring_.data() + ((frames_ - 1) % (length_ + 1)) * refs_;
}

void SequenceDistanceStream::reset() {
  frames_ = 0;
  std::fill(sums_.begin(), sums_.end(), 0u);
  std::fill(out_.begin(), out_.end(), kInvalidSequenceDistance);
}

HammingMatrix sequence_distance_matrix(const DescriptorMatrix& queries,
                                       const DescriptorMatrix& refs, std::size_t length,
                                       HammingKernel kernel) {
  check_inputs(queries, length, "query");
  if (queries.dims() != refs.dims())
    throw Error("sequence distance: queries have " + std::to_string(queries.dims()) +
                " bits, references " + std::to_string(refs.dims()));
  SequenceDistanceStream stream(refs, length, kernel);
  HammingMatrix out(static_cast<Eigen::Index>(queries.rows()),
                    static_cast<Eigen::Index>(refs.rows()));
  for (std::size_t i = 0; i < queries.rows(); ++i) {
    const auto& row = stream.push(queries.code(i));
    std::copy(row.begin(), row.end(), out.data() + i * refs.rows());
  }
  return out;
}

HammingMatrix sequence_distance_matrix_by_concatenation(const DescriptorMatrix& queries,
                                                        const DescriptorMatrix& refs,
                                                        std::size_t length, HammingKernel kernel) {
  check_inputs(queries, length, "query");
  check_inputs(refs, length, "reference");
  if (queries.dims() != refs.dims())
    throw Error("sequence distance: queries have " + std::to_string(queries.dims()) +
                " bits, references " + std::to_string(refs.dims()));
  HammingMatrix out =
      HammingMatrix::Constant(static_cast<Eigen::Index>(queries.rows()),
                              static_cast<Eigen::Index>(refs.rows()), kInvalidSequenceDistance);
  const DescriptorMatrix cq = concatenate_sequences(queries, length);
  const DescriptorMatrix cr = concatenate_sequences(refs, length);
  if (cq.empty() || cr.empty()) return out;
  const HammingMatrix h = hamming_many_to_many(cq, cr, kernel);
  out.bottomRightCorner(h.rows(), h.cols()) = h;  // starts at row and column L-1
  return out;
}

}  // namespace seqloc
