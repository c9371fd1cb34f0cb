#pragma once
// Atomic file writes: every file seqloc writes goes to a temporary file in the target's
// folder first, is fsync'ed and renamed over the target, so a crash or an error never leaves
// half a file (the old file or all of the new one).
#include <cstddef>
#include <string>

namespace seqloc {

// Writes a file atomically: a temporary file in the folder of `path` (a hidden name
// starting with '.'), filled by write(), fsync'ed and renamed over `path` by commit().
// Destroying the writer without commit() - e.g. while an exception unwinds - removes the
// temporary file. Errors throw seqloc::Error naming `path`.
class AtomicFileWriter;
// `text` written to `path` through an AtomicFileWriter: the old file or all of the new one.
void write_file_atomically(const std::string& path, const std::string& text);

class AtomicFileWriter {
 public:
  explicit AtomicFileWriter(std::string path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  void write(const void* data, std::size_t bytes);
  void write(const std::string& text) { write(text.data(), text.size()); }
  void commit();

 private:
  void discard() noexcept;

  std::string path_;
  std::string temp_path_;
  int fd_ = -1;
};

}  // namespace seqloc
