#pragma once
// Errors of every seqloc library. Library code never prints or exits: it throws
// seqloc::Error with a message naming the file (or input), the field and what was
// expected; apps turn it into a message and an exit code.
#include <stdexcept>
#include <string>

namespace seqloc {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "<where>: <what>" - the one shape of every message, so a user always sees the file.
inline Error make_error(const std::string& where, const std::string& what) {
  return Error(where.empty() ? what : where + ": " + what);
}

}  // namespace seqloc
