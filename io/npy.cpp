#include "io/npy.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <functional>
#include <limits>
#include <memory>
#include <utility>

#include "io/atomic_file.hpp"
#include "io/checksum.hpp"
#include "io/error.hpp"
#include "io/parallel.hpp"

namespace seqloc {
namespace {

// The smallest magnitude that rounds to infinity as a float32 (FLT_MAX + half an ulp);
// anything below rounds to a finite float.
constexpr double kFloatOverflow = 0x1.ffffffp127;

constexpr bool kHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;
constexpr std::size_t kHeaderAlign = 64;
// Rows are read and converted in chunks of about this many bytes.
constexpr std::size_t kChunkBytes = std::size_t{4} << 20;

std::string errno_text(int err) { return std::strerror(err); }

std::string shape_text(const std::vector<std::size_t>& shape) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

// --- input file -------------------------------------------------------------------------

class InputFile {
 public:
  explicit InputFile(const std::string& path) : path_(path) {
    // Non-blocking, so that a FIFO is refused below instead of hanging the open.
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd_ < 0) throw make_error(path, "cannot open: " + errno_text(errno));
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      const int err = errno;
      ::close(fd_);
      throw make_error(path, "cannot stat: " + errno_text(err));
    }
    if (!S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw make_error(path, "not a regular file");
    }
    size_ = static_cast<std::size_t>(st.st_size);
  }
  ~InputFile() { ::close(fd_); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  const std::string& path() const { return path_; }
  int fd() const { return fd_; }
  std::size_t size() const { return size_; }

  // Reads exactly `bytes` bytes at `offset` (the caller has checked the size).
  void read_at(std::size_t offset, void* out, std::size_t bytes) const {
    auto* p = static_cast<unsigned char*>(out);
    while (bytes > 0) {
      const ssize_t n = ::pread(fd_, p, bytes, static_cast<off_t>(offset));
      if (n < 0) {
        if (errno == EINTR) continue;
        throw make_error(path_, "read error: " + errno_text(errno));
      }
      if (n == 0) throw make_error(path_, "unexpected end of file (was it truncated meanwhile?)");
      p += n;
      offset += static_cast<std::size_t>(n);
      bytes -= static_cast<std::size_t>(n);
    }
  }

 private:
  std::string path_;
  int fd_ = -1;
  std::size_t size_ = 0;
};

// --- header dict parser -----------------------------------------------------------------

// The header is a Python dict literal such as
//   {'descr': '<f4', 'fortran_order': False, 'shape': (5, 7), }
// with exactly the keys descr, fortran_order and shape (as NumPy requires).
class HeaderParser {
 public:
  HeaderParser(const std::string& path, const std::string& text) : path_(path), text_(text) {}

  void parse(NpyHeader& h) {
    bool seen_descr = false, seen_order = false, seen_shape = false;
    skip_ws();
    expect('{', "the header must start with '{'");
    while (true) {
      skip_ws();
      if (eat('}')) break;
      if (!at_quote()) fail("expected a quoted key");
      const std::size_t key_pos = pos_;
      const std::string key = parse_string();
      skip_ws();
      expect(':', "expected ':' after key '" + key + "'");
      skip_ws();
      if (key == "descr") {
        if (seen_descr) fail_at(key_pos, "duplicate key 'descr'");
        seen_descr = true;
        if (peek() == '[')
          h.descr = parse_list_raw();
        else if (at_quote())
          h.descr = parse_string();
        else
          fail("'descr' must be a string or a list");
      } else if (key == "fortran_order") {
        if (seen_order) fail_at(key_pos, "duplicate key 'fortran_order'");
        seen_order = true;
        h.fortran_order = parse_bool();
      } else if (key == "shape") {
        if (seen_shape) fail_at(key_pos, "duplicate key 'shape'");
        seen_shape = true;
        h.shape = parse_shape();
      } else {
        fail_at(key_pos, "unknown key '" + key + "' (expected descr, fortran_order, shape)");
      }
      skip_ws();
      if (eat(',')) continue;
      if (eat('}')) break;
      fail("expected ',' or '}'");
    }
    skip_ws();
    if (pos_ != text_.size()) fail("unexpected text after the closing '}'");
    if (!seen_descr) fail_missing("descr");
    if (!seen_order) fail_missing("fortran_order");
    if (!seen_shape) fail_missing("shape");
  }

 private:
  [[noreturn]] void fail_at(std::size_t pos, const std::string& what) const {
    throw make_error(path_, "malformed .npy header: " + what + " at offset " + std::to_string(pos) +
                                " of header " + snippet());
  }
  [[noreturn]] void fail(const std::string& what) const { fail_at(pos_, what); }
  [[noreturn]] void fail_missing(const std::string& key) const {
    throw make_error(path_,
                     "malformed .npy header: missing key '" + key + "' in header " + snippet());
  }

  std::string snippet() const {
    std::string s;
    for (char c : text_.substr(0, 160)) {
      const auto u = static_cast<unsigned char>(c);
      if (c == '\n') {
        s += "\\n";
      } else if (u < 0x20 || u == 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\x%02x", u);
        s += buf;
      } else {
        s += c;
      }
    }
    // NumPy pads with spaces; they say nothing.
    while (!s.empty() && s.back() == ' ') s.pop_back();
    if (text_.size() > 160) s += "...";
    return "\"" + s + "\"";
  }

  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  bool at_quote() const { return peek() == '\'' || peek() == '"'; }
  bool eat(char c) {
    if (pos_ >= text_.size() || text_[pos_] != c) return false;
    ++pos_;
    return true;
  }
  void expect(char c, const std::string& what) {
    if (!eat(c)) fail(what);
  }
  void skip_ws() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' ||
                                   text_[pos_] == '\n' || text_[pos_] == '\r'))
      ++pos_;
  }

  std::string parse_string() {
    const char quote = text_[pos_];
    const std::size_t start = pos_++;
    std::string out;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\' && pos_ + 1 < text_.size()) ++pos_;
      out += text_[pos_++];
    }
    if (pos_ >= text_.size()) fail_at(start, "unterminated string");
    ++pos_;
    return out;
  }

  // A structured dtype is a list of tuples; it is kept as raw text (and refused later).
  std::string parse_list_raw() {
    const std::size_t start = pos_;
    int depth = 0;
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\'' || c == '"') {
        parse_string();
        continue;
      }
      ++pos_;
      if (c == '[' || c == '(') ++depth;
      if (c == ']' || c == ')') {
        if (--depth == 0) return text_.substr(start, pos_ - start);
      }
    }
    fail_at(start, "unterminated list");
  }

  bool parse_bool() {
    if (text_.compare(pos_, 4, "True") == 0) {
      pos_ += 4;
      return true;
    }
    if (text_.compare(pos_, 5, "False") == 0) {
      pos_ += 5;
      return false;
    }
    fail("'fortran_order' must be True or False");
  }

  std::vector<std::size_t> parse_shape() {
    std::vector<std::size_t> shape;
    expect('(', "'shape' must be a tuple of integers");
    skip_ws();
    if (eat(')')) return shape;  // () = a 0-d array
    while (true) {
      skip_ws();
      if (peek() < '0' || peek() > '9') fail("'shape' must be a tuple of non-negative integers");
      std::size_t v = 0;
      while (peek() >= '0' && peek() <= '9') {
        const auto digit = static_cast<std::size_t>(peek() - '0');
        if (v > (std::numeric_limits<std::size_t>::max() - digit) / 10)
          fail("a 'shape' entry is too large");
        v = v * 10 + digit;
        ++pos_;
      }
      if (peek() == 'L' || peek() == 'l') ++pos_;  // Python 2 long literals
      shape.push_back(v);
      skip_ws();
      if (eat(',')) {
        skip_ws();
        if (eat(')')) break;
        continue;
      }
      if (eat(')')) {
        if (shape.size() == 1) fail("'shape' (n) is not a tuple; a 1-tuple is written (n,)");
        break;
      }
      fail("expected ',' or ')' in 'shape'");
    }
    return shape;
  }

  const std::string& path_;
  const std::string& text_;
  std::size_t pos_ = 0;
};

NpyHeader parse_header(const InputFile& f) {
  const std::string& path = f.path();
  unsigned char pre[12] = {};
  const std::size_t have = std::min<std::size_t>(sizeof pre, f.size());
  f.read_at(0, pre, have);
  if (have < kMagicSize + 2 || std::memcmp(pre, kMagic, kMagicSize) != 0)
    throw make_error(path, "not a .npy file (bad magic: it must start with \\x93NUMPY)");
  NpyHeader h;
  h.major = pre[6];
  h.minor = pre[7];
  if (h.major < 1 || h.major > 3 || h.minor != 0)
    throw make_error(path, "unsupported .npy format version " + std::to_string(h.major) + "." +
                               std::to_string(h.minor) + " (supported: 1.0, 2.0, 3.0)");
  const std::size_t len_size = h.major == 1 ? 2 : 4;
  const std::size_t prefix = kMagicSize + 2 + len_size;
  if (f.size() < prefix)
    throw make_error(
        path, "truncated .npy header (the file has only " + std::to_string(f.size()) + " bytes)");
  std::size_t header_len = 0;
  for (std::size_t i = 0; i < len_size; ++i)
    header_len |= static_cast<std::size_t>(pre[kMagicSize + 2 + i]) << (8 * i);
  if (header_len > f.size() - prefix)
    throw make_error(path, "truncated .npy header: it says " + std::to_string(header_len) +
                               " header bytes, the file has " + std::to_string(f.size() - prefix) +
                               " after the preamble");
  std::string text(header_len, '\0');
  f.read_at(prefix, text.data(), header_len);
  HeaderParser(path, text).parse(h);
  h.data_offset = prefix + header_len;
  h.file_size = f.size();
  return h;
}

// --- dtype and layout -------------------------------------------------------------------

enum class Kind { F2, F4, F8, U1, U8 };

struct DType {
  Kind kind;
  std::size_t size;
  bool swap;  // file byte order differs from the host's
  bool is_float() const { return kind == Kind::F2 || kind == Kind::F4 || kind == Kind::F8; }
};

const char* const kSupported = "supported: float32, float16, float64, uint8, uint64";

DType parse_dtype(const std::string& path, const std::string& descr) {
  if (!descr.empty() && descr[0] == '[')
    throw make_error(path,
                     "unsupported dtype: structured array " + descr + " (" + kSupported + ")");
  std::string body = descr;
  char order = '|';
  if (!body.empty() && std::strchr("<>|=", body[0]) != nullptr) {
    order = body[0];
    body.erase(0, 1);
  }
  if (!body.empty() && body[0] == 'O')
    throw make_error(path, "object arrays (dtype '" + descr +
                               "', stored with pickle) are not supported: save a numeric array");
  DType t{Kind::F4, 4, false};
  if (body == "f2")
    t = {Kind::F2, 2, false};
  else if (body == "f4")
    t = {Kind::F4, 4, false};
  else if (body == "f8")
    t = {Kind::F8, 8, false};
  else if (body == "u1")
    t = {Kind::U1, 1, false};
  else if (body == "u8")
    t = {Kind::U8, 8, false};
  else
    throw make_error(path, "unsupported dtype '" + descr + "' (" + kSupported + ")");
  if (order == '|' && t.size > 1)
    throw make_error(path, "dtype '" + descr + "' has no byte order ('|' is for 1-byte types)");
  const bool file_little = order == '<' || (order == '=' && kHostLittleEndian);
  t.swap = t.size > 1 && order != '|' && file_little != kHostLittleEndian;
  return t;
}

struct Layout {
  std::size_t rows = 0;
  std::size_t cols = 0;
  std::size_t data_bytes = 0;
};

Layout check_layout(const std::string& path, const NpyHeader& h, const DType& t) {
  if (h.fortran_order)
    throw make_error(path,
                     "Fortran-order arrays are not supported (fortran_order is True): save "
                     "np.ascontiguousarray(a)");
  if (h.shape.empty()) throw make_error(path, "0-d (scalar) array; expected shape [N, D] or [D]");
  if (h.shape.size() > 2)
    throw make_error(path, std::to_string(h.shape.size()) + "-d array of shape " +
                               shape_text(h.shape) + "; expected [N, D] or [D]");
  Layout l;
  l.rows = h.shape.size() == 2 ? h.shape[0] : 1;
  l.cols = h.shape.back();
  for (std::size_t d : h.shape)
    if (d == 0) throw make_error(path, "shape " + shape_text(h.shape) + " has a zero dimension");
  const std::size_t max = std::numeric_limits<std::size_t>::max();
  if (l.cols > max / t.size || l.rows > max / (l.cols * t.size))
    throw make_error(path, "shape " + shape_text(h.shape) + " is too large");
  l.data_bytes = l.rows * l.cols * t.size;
  const std::size_t available = h.file_size - h.data_offset;
  const std::string needs = "shape " + shape_text(h.shape) + " of '" + h.descr + "' needs " +
                            std::to_string(l.data_bytes) + " data bytes";
  if (available < l.data_bytes)
    throw make_error(path, "truncated data: " + needs + ", the file has " +
                               std::to_string(available) + " after the header");
  if (available > l.data_bytes)
    throw make_error(path, std::to_string(available - l.data_bytes) +
                               " extra bytes after the data (" + needs + ")");
  return l;
}

// --- element conversion -----------------------------------------------------------------

inline std::uint16_t load16(const unsigned char* p, bool swap) {
  std::uint16_t v;
  std::memcpy(&v, p, sizeof v);
  return swap ? __builtin_bswap16(v) : v;
}
inline std::uint32_t load32(const unsigned char* p, bool swap) {
  std::uint32_t v;
  std::memcpy(&v, p, sizeof v);
  return swap ? __builtin_bswap32(v) : v;
}
inline std::uint64_t load64(const unsigned char* p, bool swap) {
  std::uint64_t v;
  std::memcpy(&v, p, sizeof v);
  return swap ? __builtin_bswap64(v) : v;
}

std::string value_text(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

[[noreturn]] void fail_value(const std::string& path, std::size_t row, std::size_t col, double v,
                             const char* problem) {
  throw make_error(path, std::string(problem) + " " + value_text(v) + " at row " +
                             std::to_string(row) + ", column " + std::to_string(col) +
                             " (0-based)");
}

void check_finite_row(const std::string& path, std::size_t row, const float* v, std::size_t cols,
                      bool allow_infinite) {
  for (std::size_t c = 0; c < cols; ++c) {
    if (std::isfinite(v[c])) continue;
    if (std::isnan(v[c]) || !allow_infinite) fail_value(path, row, c, v[c], "non-finite value");
  }
}

void convert_float_row(const std::string& path, std::size_t row, const unsigned char* src,
                       const DType& t, std::size_t cols, float* dst, bool allow_infinite) {
  switch (t.kind) {
    case Kind::F4:
      for (std::size_t c = 0; c < cols; ++c) {
        const std::uint32_t bits = load32(src + 4 * c, t.swap);
        std::memcpy(dst + c, &bits, sizeof bits);
      }
      break;
    case Kind::F2:
      for (std::size_t c = 0; c < cols; ++c) dst[c] = half_to_float(load16(src + 2 * c, t.swap));
      break;
    case Kind::F8:
      for (std::size_t c = 0; c < cols; ++c) {
        const std::uint64_t bits = load64(src + 8 * c, t.swap);
        double d;
        std::memcpy(&d, &bits, sizeof d);
        if (std::isfinite(d) && std::fabs(d) >= kFloatOverflow)
          fail_value(path, row, c, d, "float64 value out of float32 range:");
        dst[c] = static_cast<float>(d);  // +-Inf and NaN stay what they are
      }
      break;
    case Kind::U1:
      for (std::size_t c = 0; c < cols; ++c) dst[c] = static_cast<float>(src[c]);
      break;
    case Kind::U8:
      throw make_error(path, "uint64 data is not a float matrix");
  }
  check_finite_row(path, row, dst, cols, allow_infinite);
}

// Every bit at or beyond `bits` of a uint8 code row must be zero.
void check_padding_u1(const std::string& path, std::size_t row, const unsigned char* src,
                      std::size_t bytes, std::size_t bits) {
  for (std::size_t j = bits / 8; j < bytes; ++j) {
    const unsigned mask = 8 * j >= bits ? 0xFFu : (0xFFu << (bits - 8 * j)) & 0xFFu;
    if ((src[j] & mask) != 0) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02x", src[j]);
      throw make_error(path, "row " + std::to_string(row) + " has nonzero bits at or beyond bit " +
                                 std::to_string(bits) + " (byte " + std::to_string(j) + " = " +
                                 buf + "): the codes are longer than " + std::to_string(bits) +
                                 " bits");
    }
  }
}

void check_padding_u8(const std::string& path, std::size_t row, const unsigned char* src,
                      std::size_t words, std::size_t bits, bool swap) {
  for (std::size_t w = bits / 64; w < words; ++w) {
    const std::uint64_t mask =
        64 * w >= bits ? ~std::uint64_t{0} : ~std::uint64_t{0} << (bits - 64 * w);
    if ((load64(src + 8 * w, swap) & mask) != 0)
      throw make_error(path, "row " + std::to_string(row) + " has nonzero bits at or beyond bit " +
                                 std::to_string(bits) + " (in word " + std::to_string(w) +
                                 "): the codes are longer than " + std::to_string(bits) + " bits");
  }
}

// Calls fn(first_row, count, bytes) over the data in chunks of whole rows.
template <typename Fn>
void for_each_chunk(const InputFile& f, std::size_t offset, std::size_t row_bytes, std::size_t rows,
                    Fn&& fn) {
  const std::size_t chunk_rows = std::max<std::size_t>(1, kChunkBytes / row_bytes);
  std::vector<unsigned char> buf(std::min(rows, chunk_rows) * row_bytes);
  for (std::size_t first = 0; first < rows; first += chunk_rows) {
    const std::size_t count = std::min(chunk_rows, rows - first);
    f.read_at(offset + first * row_bytes, buf.data(), count * row_bytes);
    fn(first, count, buf.data());
  }
}

// Maps the whole file read-only; null when mapping fails (the caller copies instead).
std::shared_ptr<const void> map_file(const InputFile& f) {
  void* p = ::mmap(nullptr, f.size(), PROT_READ, MAP_SHARED, f.fd(), 0);
  if (p == MAP_FAILED) return nullptr;
  const std::size_t len = f.size();
  return std::shared_ptr<const void>(p,
                                     [len](const void* q) { ::munmap(const_cast<void*>(q), len); });
}

void fail_checksum(const std::string& path, std::uint32_t got, const NpyReadOptions& opts) {
  throw make_error(path, "checksum mismatch: CRC32 " + hex32(got) + ", " + opts.crc32_origin +
                             " " + hex32(*opts.crc32) + " (the file is corrupt or was changed)");
}

// The values of a mapped file checked by `check(first row, rows, their bytes)` in pieces on
// every core, and - when opts.crc32 is set - the file's CRC32 computed in the same pass:
// each block of rows is checksummed and then checked while it is in cache, the blocks' CRCs
// joined in order (crc32_join). One read of the mapped pages instead of a checksum pass
// and then a value pass (`seqloc bench float16-map`, docs/scale.md). The error of the
// lowest failing piece is the one thrown, so the message names the first bad row as a
// sequential check would.
void check_mapped(const std::string& path, const unsigned char* base, std::size_t file_size,
                  std::size_t data_offset, std::size_t row_bytes, std::size_t rows,
                  const NpyReadOptions& opts,
                  const std::function<void(std::size_t, std::size_t, const unsigned char*)>& check) {
  const bool crc = opts.crc32.has_value();
  const std::size_t block_rows = std::max<std::size_t>(1, (std::size_t{256} << 10) / std::max<std::size_t>(1, row_bytes));
  const std::size_t piece_rows = block_rows * 32;  // ~8 MB a task
  const std::size_t pieces = rows == 0 ? 0 : (rows + piece_rows - 1) / piece_rows;
  std::vector<std::uint32_t> crcs(pieces, 0);
  // With a checksum, a piece's bad value does not stop its CRC: a file that differs from
  // its checksum is reported as that (corrupt or changed), not by the first odd value in it.
  std::vector<std::exception_ptr> bad(pieces);
  parallel_for_index(pieces, [&](std::size_t p) {
    const std::size_t first = p * piece_rows, last = std::min(rows, first + piece_rows);
    std::uint32_t c = 0;
    for (std::size_t b = first; b < last; b += block_rows) {
      const std::size_t n = std::min(block_rows, last - b);
      const unsigned char* bytes = base + data_offset + b * row_bytes;
      if (crc) c = crc32_update(c, bytes, n * row_bytes);
      if (bad[p]) continue;
      if (!crc) {
        check(b, n, bytes);
        continue;
      }
      try {
        check(b, n, bytes);
      } catch (...) {
        bad[p] = std::current_exception();
      }
    }
    crcs[p] = c;
  });
  if (!crc) return;
  std::uint32_t c = crc32_update(0, base, data_offset);
  for (std::size_t p = 0; p < pieces; ++p) {
    const std::size_t first = p * piece_rows, last = std::min(rows, first + piece_rows);
    c = crc32_join(c, crcs[p], (last - first) * row_bytes);
  }
  const std::size_t data_end = data_offset + rows * row_bytes;
  if (file_size > data_end) c = crc32_update(c, base + data_end, file_size - data_end);
  if (c != *opts.crc32) fail_checksum(path, c, opts);
  for (const auto& e : bad)
    if (e) std::rethrow_exception(e);
}

// --- writing ----------------------------------------------------------------------------

std::string make_header(const std::string& descr, std::size_t rows, std::size_t cols) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" +
                     std::to_string(rows) + ", " + std::to_string(cols) + "), }";
  const std::size_t fixed = kMagicSize + 2 + 2 + dict.size() + 1;  // + the final '\n'
  dict.append((kHeaderAlign - fixed % kHeaderAlign) % kHeaderAlign, ' ');
  dict.push_back('\n');
  std::string out(kMagic, kMagicSize);
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(dict.size() & 0xFF));
  out.push_back(static_cast<char>((dict.size() >> 8) & 0xFF));
  return out + dict;
}

// Writes `count` values of T in little-endian order.
template <typename T>
void write_little_endian(AtomicFileWriter& w, const T* data, std::size_t count) {
  if (kHostLittleEndian || sizeof(T) == 1) {
    w.write(data, count * sizeof(T));
    return;
  }
  std::vector<unsigned char> buf;
  const std::size_t chunk = kChunkBytes / sizeof(T);
  for (std::size_t first = 0; first < count; first += chunk) {
    const std::size_t n = std::min(chunk, count - first);
    buf.resize(n * sizeof(T));
    for (std::size_t i = 0; i < n; ++i) {
      unsigned char* p = buf.data() + i * sizeof(T);
      std::memcpy(p, data + first + i, sizeof(T));
      std::reverse(p, p + sizeof(T));
    }
    w.write(buf.data(), buf.size());
  }
}

template <typename T>
void write_matrix(const std::string& path, const T* data, std::size_t rows, std::size_t cols,
                  const char* descr) {
  if (cols == 0) throw make_error(path, "cannot write a matrix with 0 columns");
  if (rows > 0 && data == nullptr) throw make_error(path, "null data to write");
  if (rows > std::numeric_limits<std::size_t>::max() / cols / sizeof(T))
    throw make_error(path, "matrix too large to write");
  AtomicFileWriter w(path);
  w.write(make_header(descr, rows, cols));
  write_little_endian(w, data, rows * cols);
  w.commit();
}


}  // namespace

// --- public API -------------------------------------------------------------------------

float half_to_float(std::uint16_t h) {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  const std::uint32_t exp = (h >> 10) & 0x1Fu;
  std::uint32_t mant = h & 0x3FFu;
  std::uint32_t bits;
  if (exp == 0x1F) {
    bits = sign | 0x7F800000u | (mant << 13);  // Inf (mant 0) or NaN (payload kept)
  } else if (exp != 0) {
    bits = sign | ((exp + (127 - 15)) << 23) | (mant << 13);
  } else if (mant == 0) {
    bits = sign;  // +-0
  } else {
    // Subnormal: mant * 2^-24. Shift the leading one up to the implicit bit position.
    std::uint32_t e = 127 - 14;
    while ((mant & 0x400u) == 0) {
      mant <<= 1;
      --e;
    }
    bits = sign | (e << 23) | ((mant & 0x3FFu) << 13);
  }
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

NpyHeader read_npy_header(const std::string& path) {
  InputFile f(path);
  return parse_header(f);
}

DescriptorMatrix read_npy_descriptors(const std::string& path, const NpyReadOptions& opts) {
  InputFile f(path);
  const NpyHeader h = parse_header(f);
  const DType t = parse_dtype(path, h.descr);
  const Layout l = check_layout(path, h, t);
  const std::size_t row_bytes = l.cols * t.size;
  const bool aligned = kHostLittleEndian && !t.swap && h.data_offset % 8 == 0;
  // A file that is copied, not mapped: its checksum in a pass of its own, before its values.
  auto verify_copied = [&] {
    if (!opts.crc32) return;
    const std::uint32_t c = file_crc32(path);
    if (c != *opts.crc32) fail_checksum(path, c, opts);
  };

  if (t.kind == Kind::F2 && opts.keep_float16) {
    // float16 kept as it is: no conversion, mapped when the layout allows; every value is
    // checked finite (exponent bits not all ones).
    // In blocks without an early exit (the compiler vectorises the test; a mapped 8 GB map
    // is checked at memory speed), the place of a bad value looked up only when there is one.
    auto check_half_rows = [&](std::size_t first, std::size_t count, const std::uint16_t* v) {
      constexpr std::size_t kBlock = 4096;
      const std::size_t n = count * l.cols;
      for (std::size_t b = 0; b < n; b += kBlock) {
        const std::size_t e = std::min(n, b + kBlock);
        unsigned bad = 0;
        for (std::size_t i = b; i < e; ++i) bad |= (v[i] & 0x7C00u) == 0x7C00u;
        if (bad == 0) continue;
        for (std::size_t i = b; i < e; ++i)
          if ((v[i] & 0x7C00u) == 0x7C00u)
            fail_value(path, first + i / l.cols, i % l.cols, half_to_float(v[i]),
                       "non-finite value");
      }
    };
    if (opts.memory_map && aligned) {
      if (auto map = map_file(f)) {
        const auto* base = static_cast<const unsigned char*>(map.get());
        check_mapped(path, base, f.size(), h.data_offset, row_bytes, l.rows, opts,
                     [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                       check_half_rows(first, count, reinterpret_cast<const std::uint16_t*>(bytes));
                     });
        const auto* data = reinterpret_cast<const std::uint16_t*>(base + h.data_offset);
        return DescriptorMatrix::wrap_floats16(data, l.rows, l.cols, std::move(map));
      }
    }
    verify_copied();
    auto m = DescriptorMatrix::floats16(l.rows, l.cols);
    for_each_chunk(f, h.data_offset, row_bytes, l.rows,
                   [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                     std::uint16_t* dst = m.mutable_half_vec(first);
                     for (std::size_t i = 0; i < count * l.cols; ++i)
                       dst[i] = load16(bytes + 2 * i, t.swap);
                     check_half_rows(first, count, dst);
                   });
    return m;
  }
  if (t.is_float()) {
    if (opts.memory_map && aligned && t.kind == Kind::F4) {
      if (auto map = map_file(f)) {
        const auto* base = static_cast<const unsigned char*>(map.get());
        check_mapped(path, base, f.size(), h.data_offset, row_bytes, l.rows, opts,
                     [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                       const auto* v = reinterpret_cast<const float*>(bytes);
                       for (std::size_t r = 0; r < count; ++r)
                         check_finite_row(path, first + r, v + r * l.cols, l.cols, false);
                     });
        const auto* data = reinterpret_cast<const float*>(base + h.data_offset);
        return DescriptorMatrix::wrap_floats(data, l.rows, l.cols, std::move(map));
      }
    }
    verify_copied();
    auto m = DescriptorMatrix::floats(l.rows, l.cols);
    for_each_chunk(f, h.data_offset, row_bytes, l.rows,
                   [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                     for (std::size_t i = 0; i < count; ++i)
                       convert_float_row(path, first + i, bytes + i * row_bytes, t, l.cols,
                                         m.mutable_vec(first + i), false);
                   });
    return m;
  }

  // Packed binary codes.
  const std::size_t row_bits = row_bytes * 8;
  if (opts.bits > row_bits)
    throw make_error(path, "the requested code length of " + std::to_string(opts.bits) +
                               " bits exceeds the " + std::to_string(row_bits) + " bits of a row");
  const std::size_t bits = opts.bits == 0 ? row_bits : opts.bits;
  const std::size_t words = (bits + 63) / 64;
  auto check_row = [&](std::size_t r, const unsigned char* src) {
    if (t.kind == Kind::U1)
      check_padding_u1(path, r, src, l.cols, bits);
    else
      check_padding_u8(path, r, src, l.cols, bits, t.swap);
  };

  if (opts.memory_map && aligned && words * 8 == row_bytes) {
    if (auto map = map_file(f)) {
      const auto* file = static_cast<const unsigned char*>(map.get());
      check_mapped(path, file, f.size(), h.data_offset, row_bytes, l.rows, opts,
                   [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                     for (std::size_t r = 0; r < count; ++r)
                       check_row(first + r, bytes + r * row_bytes);
                   });
      const auto* base = file + h.data_offset;
      return DescriptorMatrix::wrap_binary(reinterpret_cast<const std::uint64_t*>(base), l.rows,
                                           bits, std::move(map));
    }
  }
  verify_copied();
  auto m = DescriptorMatrix::binary(l.rows, bits);
  for_each_chunk(f, h.data_offset, row_bytes, l.rows,
                 [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                   for (std::size_t i = 0; i < count; ++i) {
                     const unsigned char* src = bytes + i * row_bytes;
                     check_row(first + i, src);
                     std::uint64_t* dst = m.mutable_code(first + i);
                     if (t.kind == Kind::U1) {
                       const std::size_t n = std::min(row_bytes, words * 8);
                       for (std::size_t j = 0; j < n; ++j)
                         dst[j / 8] |= static_cast<std::uint64_t>(src[j]) << (8 * (j % 8));
                     } else {
                       for (std::size_t w = 0; w < words; ++w) dst[w] = load64(src + 8 * w, t.swap);
                     }
                   }
                 });
  return m;
}

FloatMatrix read_npy_float_matrix(const std::string& path, bool allow_infinite) {
  InputFile f(path);
  const NpyHeader h = parse_header(f);
  const DType t = parse_dtype(path, h.descr);
  if (t.kind == Kind::U8)
    throw make_error(path, "dtype '" + h.descr +
                               "' is not a value matrix (supported: float32, float16, float64, "
                               "uint8)");
  const Layout l = check_layout(path, h, t);
  FloatMatrix out;
  out.rows = l.rows;
  out.cols = l.cols;
  out.values.resize(l.rows * l.cols);
  const std::size_t row_bytes = l.cols * t.size;
  for_each_chunk(f, h.data_offset, row_bytes, l.rows,
                 [&](std::size_t first, std::size_t count, const unsigned char* bytes) {
                   for (std::size_t i = 0; i < count; ++i)
                     convert_float_row(path, first + i, bytes + i * row_bytes, t, l.cols,
                                       out.values.data() + (first + i) * l.cols, allow_infinite);
                 });
  return out;
}

void write_npy(const std::string& path, const DescriptorMatrix& m) {
  if (m.empty()) throw make_error(path, "nothing to write: the descriptor matrix has no rows");
  if (m.is_float16()) {
    write_matrix(path, m.half_vec(0), m.rows(), m.dims(), "<f2");
    return;
  }
  if (m.is_pq()) {  // uint8 [N, M]: the codes; the codebook is the caller's to write
    AtomicFileWriter w(path);
    w.write(make_header("|u1", m.rows(), m.row_bytes()));
    w.write(reinterpret_cast<const char*>(m.pq_code(0)), m.rows() * m.row_bytes());
    w.commit();
    return;
  }
  if (!m.is_binary()) {
    write_matrix(path, m.vec(0), m.rows(), m.dims(), "<f4");
    return;
  }
  AtomicFileWriter w(path);
  w.write(make_header("|u1", m.rows(), m.words_per_row() * 8));
  // Words in little-endian byte order = byte k / 8 holds bits k .. k + 7, LSB first.
  write_little_endian(w, m.code(0), m.rows() * m.words_per_row());
  w.commit();
}

void write_npy_matrix(const std::string& path, const float* data, std::size_t rows,
                      std::size_t cols) {
  write_matrix(path, data, rows, cols, "<f4");
}
void write_npy_matrix(const std::string& path, const double* data, std::size_t rows,
                      std::size_t cols) {
  write_matrix(path, data, rows, cols, "<f8");
}
void write_npy_matrix(const std::string& path, const std::int32_t* data, std::size_t rows,
                      std::size_t cols) {
  write_matrix(path, data, rows, cols, "<i4");
}
void write_npy_matrix(const std::string& path, const std::uint32_t* data, std::size_t rows,
                      std::size_t cols) {
  write_matrix(path, data, rows, cols, "<u4");
}

std::string npy_header_bytes(const std::string& descr, std::size_t rows, std::size_t cols) {
  return make_header(descr, rows, cols);
}

}  // namespace seqloc
