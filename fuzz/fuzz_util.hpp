#pragma once
// Shared by the libFuzzer targets: the input written to a file of this process (most
// readers take a path, as the command line gives them), and the rule of every target - a
// reader may refuse bad bytes only with seqloc::Error; anything else (another exception, a
// sanitizer report, an allocation over libFuzzer's -malloc_limit_mb) is a finding.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "io/error.hpp"

namespace seqloc::fuzz {

// A folder of this process, removed at exit.
inline const std::filesystem::path& work_dir() {
  static const std::filesystem::path dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::filesystem::path d = std::filesystem::path(base && *base ? base : "/tmp") /
                              ("seqloc-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(work_dir(), ec);
    });
    return d;
  }();
  return dir;
}

// Writes the input to `name` in the work folder; returns its path.
inline std::string write_input(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string path = (work_dir() / name).string();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

// Runs `read`; a seqloc::Error is the reader refusing the input (fine), anything else
// propagates and libFuzzer reports it.
template <class F>
void expect_only_seqloc_errors(F&& read) {
  try {
    read();
  } catch (const Error&) {
  }
}

}  // namespace seqloc::fuzz
