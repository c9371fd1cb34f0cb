#pragma once
// CRC32 (zlib's: the same value as Python's zlib.crc32 of the file's bytes), of memory and of
// files, in pieces that can run on several cores and be joined.
#include <cstddef>
#include <cstdint>
#include <string>

namespace seqloc {

// The CRC32 of `bytes` bytes at `data`, continuing `crc` (0 to start).
std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t bytes);

// The CRC32 of A followed by B from crc(A), crc(B) and B's length (zlib's crc32_combine).
std::uint32_t crc32_join(std::uint32_t crc_a, std::uint32_t crc_b, std::uint64_t bytes_b);

// The CRC32 of a file.
std::uint32_t file_crc32(const std::string& path);
// The same, a file of at least 2 * piece_bytes read in pieces on every core (at most 8) and
// the pieces' CRCs joined; 0 = one piece. file_crc32(path) uses pieces of 256 MB.
std::uint32_t file_crc32(const std::string& path, std::uint64_t piece_bytes);

// "0a1b2c3d": how manifests and messages write a CRC32.
std::string hex32(std::uint32_t v);

}  // namespace seqloc
