#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>

#include "io/error.hpp"

namespace seqloc {
namespace {

std::string errno_text(int err) { return std::strerror(err); }

std::string folder_of(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

}  // namespace

// --- AtomicFileWriter -------------------------------------------------------------------

AtomicFileWriter::AtomicFileWriter(std::string path) : path_(std::move(path)) {
  const auto slash = path_.rfind('/');
  const std::string base = slash == std::string::npos ? path_ : path_.substr(slash + 1);
  if (base.empty() || base == "." || base == "..")
    throw make_error(path_, "not a file name to write to");
  // A device, FIFO or socket at the target is never replaced by a regular file.
  struct stat target {};
  // (A folder there makes the rename fail, as any rename over a folder.)
  if (::stat(path_.c_str(), &target) == 0 && !S_ISREG(target.st_mode) && !S_ISDIR(target.st_mode))
    throw make_error(path_,
                     "exists and is not a regular file (a device, FIFO or socket); refusing to "
                     "replace it");
  const std::string prefix = (slash == std::string::npos ? "" : path_.substr(0, slash + 1)) + "." +
                             base + ".tmp-" + std::to_string(::getpid()) + "-";
  static std::atomic<unsigned> counter{0};
  for (int attempt = 0; attempt < 100; ++attempt) {
    temp_path_ = prefix + std::to_string(counter++);
    fd_ = ::open(temp_path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ >= 0) return;
    if (errno != EEXIST) {
      const int err = errno;
      temp_path_.clear();
      throw make_error(
          path_, "cannot create a temporary file in " + folder_of(path_) + ": " + errno_text(err));
    }
  }
  temp_path_.clear();
  throw make_error(path_, "cannot create a temporary file: too many stale temporary files");
}

AtomicFileWriter::~AtomicFileWriter() { discard(); }

void write_file_atomically(const std::string& path, const std::string& text) {
  AtomicFileWriter w(path);
  w.write(text);
  w.commit();
}

void AtomicFileWriter::discard() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temp_path_.empty()) ::unlink(temp_path_.c_str());
  temp_path_.clear();
}

void AtomicFileWriter::write(const void* data, std::size_t bytes) {
  if (fd_ < 0) throw make_error(path_, "write after commit or failure");
  const auto* p = static_cast<const unsigned char*>(data);
  while (bytes > 0) {
    const ssize_t n = ::write(fd_, p, std::min<std::size_t>(bytes, std::size_t{1} << 30));
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      discard();
      throw make_error(path_, "write failed: " + errno_text(err));
    }
    p += n;
    bytes -= static_cast<std::size_t>(n);
  }
}

void AtomicFileWriter::commit() {
  if (fd_ < 0) throw make_error(path_, "commit after commit or failure");
  auto fail = [this](const char* what) {
    const int err = errno;
    discard();
    throw make_error(path_, std::string(what) + ": " + errno_text(err));
  };
  if (::fsync(fd_) != 0) fail("fsync failed");
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) fail("close failed");
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) fail("cannot rename the temporary file");
  temp_path_.clear();
  // Make the rename itself durable; a failure here does not undo a complete file.
  const int dir = ::open(folder_of(path_).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

}  // namespace seqloc
