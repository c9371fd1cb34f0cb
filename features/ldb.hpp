#pragma once
// LDB (Local Difference Binary) as a global image descriptor, exactly as specified in
// shared/docs/descriptors.md (ABLE-M): 64x64 bilinear resize, 7x7 Gaussian blur (sigma 2,
// reflect-101), a 60x60 window at (33, 33), grid levels 2..5, per cell the intensity sum
// and the two half-differences, three bits per cell pair: 1386 bits in all.
//
// A selection picks which of the 1386 bits make the code (in the selection's order); the
// selection is part of the descriptor's identity and is recorded wherever codes are stored.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace seqloc {

constexpr std::size_t kLdbFullBits = 1386;

struct LdbSelection {
  // "full" (all 1386 in order), "even256" (the default, see default_ldb_selection()),
  // "learned:<hash>" or any user-given name for a selection read from a file.
  std::string name;
  std::vector<std::uint16_t> bits;  // indices into the full string, each < 1386, no repeats

  std::size_t size() const { return bits.size(); }
  // FNV-1a over the indices: a short fingerprint a map file records next to the name.
  std::uint64_t fingerprint() const;
  bool operator==(const LdbSelection& o) const { return name == o.name && bits == o.bits; }
};

LdbSelection full_ldb_selection();
// The default: 256 bits evenly spaced over the full string, bit k = floor(k * 1386 / 256).
// Even spacing takes bits from every level and all three tests in proportion; measured on
// Nordland with the graph search it did as well as all 1386 bits (docs/descriptors.md).
LdbSelection default_ldb_selection();
// Validates indices (range, repeats); throws seqloc::Error naming `where`.
LdbSelection make_ldb_selection(std::string name, std::vector<std::uint16_t> bits,
                                const std::string& where = "LDB selection");

// Learns a selection from full-length codes of a user's images, as ORB's rBRIEF does:
// bits ordered by |mean - 0.5|, each taken when its absolute correlation with every bit
// already chosen is below a threshold that starts at `max_correlation` and is raised in
// steps of 0.05 until `count` bits are chosen. Deterministic; needs at least 2 images.
class DescriptorMatrix;
LdbSelection learn_ldb_selection(const DescriptorMatrix& full_codes, std::size_t count,
                                 double max_correlation = 0.2);

class Ldb {
 public:
  explicit Ldb(LdbSelection selection = default_ldb_selection());

  std::size_t bits() const { return selection_.size(); }
  std::size_t words() const { return (bits() + 63) / 64; }
  const LdbSelection& selection() const { return selection_; }

  // One 8-bit single-channel image of any size -> a code of bits() bits written to
  // out[0 .. words()), unused high bits zero. Throws seqloc::Error on an empty or
  // non-8-bit-grey image.
  void describe(const cv::Mat& grey8, std::uint64_t* out) const;

  // The full 1386-bit string of an image, as bools in bit order (for tests and learning).
  static std::vector<bool> full_bits(const cv::Mat& grey8);

 private:
  LdbSelection selection_;
};

}  // namespace seqloc
