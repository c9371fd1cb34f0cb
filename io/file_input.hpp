#pragma once
// Opening outside files safely: the type is checked on the open descriptor before anything
// is read (opened non-blocking, so a FIFO or device named as an input is refused instead of
// hanging the program), and sizes are bounded before they are allocated.
#include <cstddef>
#include <string>

namespace seqloc {

// Opens `path` for reading; throws seqloc::Error "<path>: ..." when it cannot be opened or
// is not a regular file. Returns the descriptor (blocking mode restored); the caller closes it.
int open_regular_file(const std::string& path, std::size_t* size = nullptr);

// Throws unless `path` is a regular file that can be opened (before a stream opens it).
void require_regular_file(const std::string& path);

// The whole of a regular file of at most `max_bytes` bytes (`what` names it in messages).
std::string read_regular_file(const std::string& path, const std::string& what,
                              std::size_t max_bytes = std::size_t{64} << 20);

}  // namespace seqloc
