#include "io/checksum.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "io/error.hpp"
#include "io/parallel.hpp"

namespace seqloc {

std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t bytes) {
  const auto* p = static_cast<const Bytef*>(data);
  uLong c = crc;
  while (bytes > 0) {
    const auto n = static_cast<uInt>(std::min<std::size_t>(bytes, 1u << 30));
    c = ::crc32(c, p, n);
    p += n;
    bytes -= n;
  }
  return static_cast<std::uint32_t>(c);
}

std::uint32_t crc32_join(std::uint32_t crc_a, std::uint32_t crc_b, std::uint64_t bytes_b) {
  return static_cast<std::uint32_t>(
      ::crc32_combine(crc_a, crc_b, static_cast<z_off_t>(bytes_b)));
}

std::string hex32(std::uint32_t v) {
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

namespace {
// CRC32 of bytes [from, to) of the open file `fd`.
std::uint32_t range_crc32(int fd, std::uint64_t from, std::uint64_t to, const std::string& path) {
  // Not zero-filled: only what pread() wrote is used (a zeroed 4 MB buffer per file made
  // a load of a small map cost megabytes of memset).
  constexpr std::size_t kBuffer = 1 << 20;
  const std::unique_ptr<unsigned char[]> buf(new unsigned char[kBuffer]);
  std::uint32_t crc = 0;
  while (from < to) {
    const auto want = static_cast<std::size_t>(std::min<std::uint64_t>(kBuffer, to - from));
    const ssize_t n = ::pread(fd, buf.get(), want, static_cast<off_t>(from));
    if (n < 0) throw make_error(path, "cannot read the file");
    if (n == 0) throw make_error(path, "ends early while its checksum is computed");
    crc = crc32_update(crc, buf.get(), static_cast<std::size_t>(n));
    from += static_cast<std::uint64_t>(n);
  }
  return crc;
}
}  // namespace

std::uint32_t file_crc32(const std::string& path) {
  return file_crc32(path, std::uint64_t{256} << 20);
}

std::uint32_t file_crc32(const std::string& path, std::uint64_t piece_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw make_error(path, "cannot open the file");
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    throw make_error(path, "cannot read the file");
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  // A big file (a float16 map of 10^6 x 4096 is 8 GB, one sequence) in pieces on every
  // core, joined with zlib's crc32_combine: one file's read otherwise. Measured in
  // `seqloc bench float16-map` (docs/scale.md).
  const std::size_t threads =
      piece_bytes == 0 || size < 2 * piece_bytes
          ? 1
          : static_cast<std::size_t>(std::max(1, std::min(8, cv::getNumThreads())));
  std::vector<std::uint32_t> crcs(threads, 0);
  std::vector<std::uint64_t> bounds(threads + 1);
  for (std::size_t t = 0; t <= threads; ++t) bounds[t] = size * t / threads;
  try {
    parallel_for_index(threads, [&](std::size_t t) {
      crcs[t] = range_crc32(fd, bounds[t], bounds[t + 1], path);
    });
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  std::uint32_t crc = crcs[0];
  for (std::size_t t = 1; t < threads; ++t) crc = crc32_join(crc, crcs[t], bounds[t + 1] - bounds[t]);
  return crc;
}

}  // namespace seqloc
