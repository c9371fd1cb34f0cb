#pragma once
// NumPy .npy files: descriptor matrices, cost / similarity matrices and results.
//
// Reading accepts format versions 1.0, 2.0 and 3.0 (3.0 = UTF-8 header text), C order,
// shape [N, D] or [D] (one row), and the dtypes
//   float32 'f4', float16 'f2', float64 'f8'   -> float values (converted to float32)
//   uint8 'u1'                                -> packed binary codes (or plain values in
//                                                read_npy_float_matrix)
//   uint64 'u8'                               -> packed binary codes, 64 bits per word
// in any byte order ('<', '>', '=' native, '|' for 1-byte types). Everything else is
// refused with a seqloc::Error "<path>: <problem>": bad magic, unknown version,
// malformed header dict, fortran_order True, object (pickled) arrays, other dtypes,
// 0-d or >2-d arrays, a zero dimension, a file shorter or longer than the header says,
// and NaN / Inf in float data (the message names row and column).
//
// Writing is always atomic (io/atomic_file.hpp): the bytes go to a temporary file in the
// target's folder, which is fsync'ed and then renamed over the target. On any failure the temporary file
// is removed and seqloc::Error is thrown; a half-written file is never left behind.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/descriptor_matrix.hpp"

namespace seqloc {

// The parsed preamble of a .npy file (nothing about the dtype is checked here).
struct NpyHeader {
  int major = 0;  // format version, 1..3
  int minor = 0;
  std::string descr;  // dtype string as written, e.g. "<f4"; a structured dtype keeps
                      // its raw list text, e.g. "[('a', '<f4')]"
  bool fortran_order = false;
  std::vector<std::size_t> shape;
  std::size_t data_offset = 0;  // bytes from the start of the file to the first element
  std::size_t file_size = 0;    // bytes in the whole file
};

// Reads and parses the magic, version and header dict of `path`. Throws on bad magic,
// unsupported version, a truncated or malformed header (missing / unknown / duplicate
// keys, wrong value types).
NpyHeader read_npy_header(const std::string& path);

struct NpyReadOptions {
  // Binary codes only: the real code length. 0 = all bits of the row (8 * bytes for
  // uint8, 64 * words for uint64). Must not exceed the row, and every bit at or beyond
  // `bits` in the file must be zero.
  std::size_t bits = 0;
  // Map the file read-only instead of copying it, when the layout allows: little-endian
  // host, data offset a multiple of 8, and either float32 in little-endian order, or
  // uint8 / little-endian uint64 codes whose row is exactly ceil(bits / 64) words.
  // Otherwise the file is copied as usual. Values are still validated (every page is
  // read once). A mapped file must not be truncated or rewritten in place while the
  // matrix lives (the writers here replace files by rename, which is safe).
  bool memory_map = false;
  // float16 data ('<f2', '>f2') becomes a float16 matrix (DescriptorMatrix::is_float16)
  // instead of being converted to float32: half the memory; memory-mapped under the same
  // conditions as float32. Other dtypes are read as without it.
  bool keep_float16 = false;
  // The file's CRC32 (io/checksum.hpp) when known, e.g. from a map's manifest: the
  // reader checks it - in the same pass as the values when the file is memory-mapped, a
  // piece at a time on every core while its bytes are in cache (one read of an 8 GB map
  // instead of two) - and throws "<path>: checksum mismatch: CRC32 <got>, <crc32_origin>
  // <expected> (the file is corrupt or was changed)" when they differ.
  std::optional<std::uint32_t> crc32;
  std::string crc32_origin = "expected";
};

// Reads descriptors: float dtypes -> a Float matrix [N, D]; uint8 [N, B] -> a Binary
// matrix of 8 * B bits (or opts.bits), bit k = byte k / 8, bit k % 8, least significant
// first; uint64 [N, W] -> 64 * W bits (or opts.bits), bit k = bit k % 64 of word k / 64.
DescriptorMatrix read_npy_descriptors(const std::string& path, const NpyReadOptions& opts = {});

// True when `m` wraps memory it does not own - for a matrix from read_npy_descriptors
// that means it is memory-mapped.
inline bool is_memory_mapped(const DescriptorMatrix& m) { return !m.empty() && !m.owns_memory(); }

// Writes descriptors as a version 1.0 .npy file whose data starts at a multiple of 64
// bytes (as NumPy writes it): a Float matrix as '<f4' [N, D] ('<f2' when float16); a Binary matrix as '|u1'
// [N, 8 * words_per_row()] - whole 64-bit words, so that the file can be memory-mapped
// back. The padding bits beyond dims() are zero; a reader must pass the real bit count
// (NpyReadOptions::bits = m.dims()) unless dims() is a multiple of 64. Throws for an
// empty matrix (the readers refuse zero dimensions).
void write_npy(const std::string& path, const DescriptorMatrix& m);

// The header write_npy puts in front of data of `descr` ('<f4', '<f2', '|u1') and shape
// [rows, cols] (for writers that stream the rows themselves).
std::string npy_header_bytes(const std::string& descr, std::size_t rows, std::size_t cols);

// A dense row-major matrix of float32 values (cost / similarity matrices).
struct FloatMatrix {
  std::size_t rows = 0;
  std::size_t cols = 0;
  std::vector<float> values;  // rows * cols, row-major
  float at(std::size_t row, std::size_t col) const { return values[row * cols + col]; }
};

// Reads a 2-D (or 1-D = one row) matrix of any float dtype or uint8 as float32. NaN is
// always refused (naming row and column); +-Inf too, unless `allow_infinite`.
FloatMatrix read_npy_float_matrix(const std::string& path, bool allow_infinite = false);

// Generic matrix writers ('<f4', '<f8', '<i4', '<u4' [rows, cols]), same header layout
// and atomic rule as write_npy. `rows` may be 0 (NumPy reads that; the readers here do
// not); `cols` must not be 0. `data` holds rows * cols values, row-major.
void write_npy_matrix(const std::string& path, const float* data, std::size_t rows,
                      std::size_t cols);
void write_npy_matrix(const std::string& path, const double* data, std::size_t rows,
                      std::size_t cols);
void write_npy_matrix(const std::string& path, const std::int32_t* data, std::size_t rows,
                      std::size_t cols);
void write_npy_matrix(const std::string& path, const std::uint32_t* data, std::size_t rows,
                      std::size_t cols);

// IEEE 754 binary16 bits -> float32 (exact: subnormals, +-0, +-Inf and NaN included).
float half_to_float(std::uint16_t bits);

}  // namespace seqloc
