#pragma once
// The writer lock of a map as the command line takes it: a message on standard error while
// it waits for another writer, or an error at once with --no-wait.
#include <cstdio>
#include <string>

#include "maps/map_lock.hpp"

namespace seqloc::app {

inline MapWriteLock lock_map(const std::string& dir, bool no_wait) {
  MapLockOptions o;
  o.wait = !no_wait;
  o.on_wait = [](const std::string& message) {
    std::fprintf(stderr, "%s\n", message.c_str());
    std::fflush(stderr);
  };
  return MapWriteLock::acquire(dir, o);
}

}  // namespace seqloc::app
