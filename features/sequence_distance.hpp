#pragma once
// Sequence distances of ABLE-M (docs/descriptors.md, "Sequences of descriptors").
//
// The sequence code of frame i is the concatenation of the codes of frames i-L+1 .. i.
// The Hamming distance of two such concatenations is the sum of per-frame distances along a
// diagonal of the per-frame distance matrix d:
//
//   S(i, j) = sum_{k=0}^{L-1} d(i-k, j-k) = S(i-1, j-1) + d(i, j) - d(i-L, j-L),
//
// so a stream needs one new row of N per-frame distances per query whatever L is. The
// plain way (concatenate, then Hamming) costs L times more; both give identical numbers.
//
// Invalid cells: S(i, j) needs L frames on both sides, so cells with i < L-1 or j < L-1
// hold kInvalidSequenceDistance (the largest uint32, larger than any real distance, so a
// minimum search skips them without a special case).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "features/distance.hpp"
#include "io/descriptor_matrix.hpp"

namespace seqloc {

constexpr std::uint32_t kInvalidSequenceDistance = std::numeric_limits<std::uint32_t>::max();

// Row k of the result is the sequence code of frame k+L-1: the codes of frames k .. k+L-1,
// frame k in the lowest bits, bit-exact (L * codes.dims() bits, no padding between frames).
// codes.rows() - L + 1 rows, none when there are fewer than L codes. Throws seqloc::Error
// when codes is not binary or length is 0.
DescriptorMatrix concatenate_sequences(const DescriptorMatrix& codes, std::size_t length);

// One query code at a time against a fixed reference matrix of N codes. Memory: the last
// L+1 per-frame rows (a ring buffer) and two rows of running diagonal sums, O(L * N).
// The stream keeps a pointer to `reference`, which must outlive it and not change.
class SequenceDistanceStream {
 public:
  // Throws seqloc::Error when reference is not binary, length is 0, or the kernel is not
  // available on this CPU.
  SequenceDistanceStream(const DescriptorMatrix& reference, std::size_t length,
                         HammingKernel kernel = HammingKernel::Auto);

  // Adds query frame i = frames() (reference.words_per_row() words) and returns
  // S(i, 0 .. N-1), invalid cells as kInvalidSequenceDistance. The reference stays valid
  // until the next push() or reset().
  const std::vector<std::uint32_t>& push(const std::uint64_t* query);

  // The per-frame distances d(i, 0 .. N-1) of the last push (N values; empty before one).
  const std::uint32_t* frame_distances() const;

  // Forgets every frame: the next push is frame 0 again.
  void reset();

  std::size_t length() const { return length_; }
  std::size_t frames() const { return frames_; }
  std::size_t references() const { return refs_; }

 private:
  const DescriptorMatrix* reference_;
  std::size_t length_;
  std::size_t refs_;
  HammingKernel kernel_;
  std::size_t frames_ = 0;
  std::vector<std::uint32_t> ring_;  // (L + 1) rows of d; frame i in slot i % (L + 1)
  std::vector<std::uint32_t> sums_;  // partial diagonal sums of the last frame, for all j
  std::vector<std::uint32_t> next_;  // the sums being built
  std::vector<std::uint32_t> out_;   // sums_ with the invalid cells marked
};

// Every query row (as a stream, in order) against every reference row: queries.rows() x
// refs.rows(), computed by diagonal sums.
HammingMatrix sequence_distance_matrix(const DescriptorMatrix& queries,
                                       const DescriptorMatrix& refs, std::size_t length,
                                       HammingKernel kernel = HammingKernel::Auto);

// The same numbers the plain way: concatenate L codes on both sides and run Hamming on
// the concatenations. The reference implementation the diagonal sums must agree with.
HammingMatrix sequence_distance_matrix_by_concatenation(const DescriptorMatrix& queries,
                                                        const DescriptorMatrix& refs,
                                                        std::size_t length,
                                                        HammingKernel kernel = HammingKernel::Auto);

}  // namespace seqloc
