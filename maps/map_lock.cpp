#include "maps/map_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "io/error.hpp"

namespace fs = std::filesystem;

namespace seqloc {

namespace {

std::string holder_of(int fd) {
  char buf[32] = {0};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string s(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.empty() ? "" : " (pid " + s + ")";
}

bool same_file(int fd, const std::string& path) {
  struct stat a {}, b {};
  if (::fstat(fd, &a) != 0 || ::stat(path.c_str(), &b) != 0) return false;
  return a.st_dev == b.st_dev && a.st_ino == b.st_ino;
}

int flock_retry(int fd, int op) {
  int r;
  do {
    r = ::flock(fd, op);
  } while (r != 0 && errno == EINTR);
  return r;
}

}  // namespace

MapWriteLock MapWriteLock::acquire(const std::string& dir, const MapLockOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw make_error(dir, "no such map folder");
  return acquire_file((fs::path(dir) / kMapLockFile).string(), dir, options);
}

MapWriteLock MapWriteLock::acquire_file(const std::string& lock_path, const std::string& shown,
                                        const MapLockOptions& options) {
  bool told = false;
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd < 0)
      throw make_error(shown, std::string("cannot open the lock file ") + kMapLockFile + ": " +
                                  std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw make_error(lock_path, "the lock file is not a regular file");
    }
    if (flock_retry(fd, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK) {
        const int err = errno;
        ::close(fd);
        throw make_error(shown, std::string("cannot lock the map: ") + std::strerror(err));
      }
      const std::string who = holder_of(fd);
      if (!options.wait) {
        ::close(fd);
        throw make_error(shown, "another seqloc process" + who +
                                    " is writing this map; not waiting (--no-wait)");
      }
      if (!told && options.on_wait)
        options.on_wait(shown + ": another seqloc process" + who +
                        " is writing this map; waiting for it to finish");
      told = true;
      if (flock_retry(fd, LOCK_EX) != 0) {
        const int err = errno;
        ::close(fd);
        throw make_error(shown, std::string("cannot lock the map: ") + std::strerror(err));
      }
    }
    // The folder may have been replaced while we waited by a save that did not carry this
    // lock file over (a map built anew): then lock the new folder's file.
    if (!same_file(fd, lock_path)) {
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) == 0) {
      [[maybe_unused]] const ssize_t n = ::pwrite(fd, pid.data(), pid.size(), 0);
    }
    MapWriteLock lock;
    lock.fd_ = fd;
    lock.path_ = lock_path;
    return lock;
  }
  throw make_error(shown, "cannot lock the map: its folder keeps being replaced");
}

MapWriteLock::~MapWriteLock() {
  if (fd_ >= 0) ::close(fd_);
}

MapWriteLock::MapWriteLock(MapWriteLock&& o) noexcept : fd_(o.fd_), path_(std::move(o.path_)) {
  o.fd_ = -1;
}

MapWriteLock& MapWriteLock::operator=(MapWriteLock&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    path_ = std::move(o.path_);
    o.fd_ = -1;
  }
  return *this;
}

bool MapWriteLock::is(const std::string& file) const { return fd_ >= 0 && same_file(fd_, file); }

std::size_t remove_stale_temporaries(const std::string& parent, const std::string& name,
                                     const MapWriteLock* held) {
  const std::string tmp_prefix = "." + name + ".tmp-", old_prefix = "." + name + ".old-";
  std::size_t removed = 0;
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(parent, ec)) {
    const std::string fname = e.path().filename().string();
    const bool ours = (fname.rfind(tmp_prefix, 0) == 0 && fname.size() == tmp_prefix.size() + 6) ||
                      (fname.rfind(old_prefix, 0) == 0 && fname.size() == old_prefix.size() + 6);
    std::error_code dec;
    if (!ours || !e.is_directory(dec) || e.is_symlink(dec)) continue;
    const std::string lock = (e.path() / kMapLockFile).string();
    const int fd = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) {
      // No lock file: stale only when nothing has touched the folder for a minute.
      const auto age = fs::file_time_type::clock::now() - fs::last_write_time(e.path(), dec);
      if (!dec && age > std::chrono::minutes(1)) stale.push_back(e.path());
      continue;
    }
    bool free = (held && held->held() && held->is(lock)) || flock_retry(fd, LOCK_EX | LOCK_NB) == 0;
    ::close(fd);
    if (free) stale.push_back(e.path());
  }
  for (const auto& p : stale) {
    std::error_code rec;
    if (fs::remove_all(p, rec) > 0 && !rec) ++removed;
  }
  return removed;
}

}  // namespace seqloc
