#pragma once
// One writer at a time per map: an advisory flock(2) on MAP/.seqloc.lock. A writer (map add,
// map link, a save over an existing map) holds it from before it loads the map until the new
// version is in place, so a second writer waits and then reads the first one's result - no
// update is lost. The lock file is hard-linked into every new version of the folder, so the
// lock stays the same inode across saves; acquire() checks after locking that the file it
// holds is still the map's (else it tries again on the new one).
//
// Readers take no lock: a map folder is only ever replaced whole, and load_map reads every
// file through one open handle of the folder (maps/map_io.hpp), so a load sees one version.
//
// The temporary folders of a save (.MAP.tmp-*, .MAP.old-*) hold a link to the lock file too;
// one whose lock nobody holds is a leftover of an interrupted save and is removed by the next
// save of that map (remove_stale_temporaries).
#include <functional>
#include <string>

namespace seqloc {

inline constexpr const char* kMapLockFile = ".seqloc.lock";

struct MapLockOptions {
  bool wait = true;  // false: throw at once when another process holds the lock
  // Called once, before waiting, with a message saying who holds the lock.
  std::function<void(const std::string&)> on_wait;
};

class MapWriteLock {
 public:
  MapWriteLock() = default;
  // Locks the map folder `dir` (which must exist). Throws seqloc::Error naming `dir`.
  static MapWriteLock acquire(const std::string& dir, const MapLockOptions& options = {});
  // Locks the file `lock_path` (created when missing), e.g. a new map's folder-to-be.
  static MapWriteLock acquire_file(const std::string& lock_path, const std::string& shown,
                                   const MapLockOptions& options = {});
  ~MapWriteLock();
  MapWriteLock(MapWriteLock&& o) noexcept;
  MapWriteLock& operator=(MapWriteLock&& o) noexcept;
  MapWriteLock(const MapWriteLock&) = delete;
  MapWriteLock& operator=(const MapWriteLock&) = delete;

  bool held() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }  // the lock file
  // True when `file` is (a hard link of) the locked file.
  bool is(const std::string& file) const;

 private:
  int fd_ = -1;
  std::string path_;
};

// Removes `parent/.NAME.tmp-*` and `parent/.NAME.old-*` folders of interrupted saves of the
// map `parent/NAME` that no live process holds: their lock file is unlocked, or is the one
// `held` holds (this process is not using them), or - folders without a lock file, from an
// older seqloc or a save killed in its first microseconds - unchanged for over a minute.
// Returns how many were removed; never throws (a folder it cannot remove stays).
std::size_t remove_stale_temporaries(const std::string& parent, const std::string& name,
                                     const MapWriteLock* held);

}  // namespace seqloc
