#include "io/text_descriptors.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string_view>
#include <system_error>

#include "io/atomic_file.hpp"
#include "io/error.hpp"
#include "io/image_list.hpp"

namespace seqloc {
namespace {

// The smallest magnitude that rounds to infinity as a float32 (FLT_MAX + half an ulp);
// anything below rounds to a finite float.
constexpr double kFloatOverflow = 0x1.ffffffp127;

namespace fs = std::filesystem;

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

std::string quote(std::string_view s) {
  constexpr std::size_t kMax = 60;
  std::string out(s.substr(0, kMax));
  if (s.size() > kMax) out += "...";
  return "'" + out + "'";
}

std::string read_whole_file(const std::string& path) {
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec) throw make_error(path, "cannot open: " + ec.message());
  if (!fs::is_regular_file(status)) throw make_error(path, "not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw make_error(path, "cannot open: " + std::string(std::strerror(errno)));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw make_error(path, "read error");
  return text;
}

// The whitespace-separated tokens of the first line, and where the line ends.
std::vector<std::string_view> first_line(const std::string& text, std::size_t& end) {
  end = text.find('\n');
  if (end == std::string::npos) end = text.size();
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < end) {
    while (i < end && is_space(text[i])) ++i;
    const std::size_t start = i;
    while (i < end && !is_space(text[i])) ++i;
    if (i > start) tokens.emplace_back(text.data() + start, i - start);
  }
  return tokens;
}

std::size_t parse_count(const std::string& path, std::string_view tok, const char* header) {
  std::size_t v = 0;
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (ec != std::errc() || ptr != tok.data() + tok.size())
    throw make_error(path, std::string("header: ") + quote(tok) +
                               " is not a non-negative integer (the first line must be '" + header +
                               "')");
  return v;
}

// Parses the header line: `count` integers alone on the first line.
std::vector<std::size_t> parse_header(const std::string& path, const std::string& text,
                                      const char* header, std::size_t count,
                                      std::size_t& values_start) {
  std::size_t end = 0;
  const auto tokens = first_line(text, end);
  if (text.empty())
    throw make_error(path, std::string("missing header: the file is empty (expected '") + header +
                               "' on the first line)");
  if (tokens.size() != count) {
    std::string line(text, 0, end);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    throw make_error(path, std::string("missing header: expected '") + header + "' (" +
                               std::to_string(count) + " integers) alone on the first line, got " +
                               quote(line));
  }
  std::vector<std::size_t> dims;
  for (const auto& tok : tokens) dims.push_back(parse_count(path, tok, header));
  std::size_t total = 1;
  for (std::size_t d : dims) {
    if (d == 0)
      throw make_error(path, std::string("header '") + header +
                                 "' has a zero dimension: " + std::string(text, 0, end));
    if (total > std::numeric_limits<std::size_t>::max() / d)
      throw make_error(path, "header: dimensions too large");
    total *= d;
  }
  values_start = end;
  return dims;
}

// Parses exactly `expected` numbers from text[start...]. `cols` > 0 names positions as
// row / column of a matrix, otherwise as a value index.
std::vector<float> parse_values(const std::string& path, const std::string& text, std::size_t start,
                                std::size_t expected, std::size_t cols, bool allow_infinite,
                                const std::string& header_desc) {
  std::vector<float> values;
  values.reserve(std::min(expected, text.size() / 2 + 1));
  std::size_t line =
      1 + static_cast<std::size_t>(
              std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(start), '\n'));
  std::size_t count = 0;
  std::size_t i = start;
  const std::size_t n = text.size();
  auto where = [&](std::size_t index) {
    std::string s = "line " + std::to_string(line) + ", ";
    if (cols > 0)
      s += "row " + std::to_string(index / cols) + ", column " + std::to_string(index % cols);
    else
      s += "value " + std::to_string(index);
    return s + " (0-based)";
  };
  while (true) {
    while (i < n && is_space(text[i])) {
      if (text[i] == '\n') ++line;
      ++i;
    }
    if (i >= n) break;
    const std::size_t tok_start = i;
    while (i < n && !is_space(text[i])) ++i;
    const std::string_view tok(text.data() + tok_start, i - tok_start);
    const std::size_t index = count++;
    if (index >= expected) continue;  // counted for the message below
    std::string_view num = tok;
    if (num.size() > 1 && num[0] == '+' && num[1] != '-') num.remove_prefix(1);
    double d = 0.0;
    const auto [ptr, ec] = std::from_chars(num.data(), num.data() + num.size(), d);
    if (ec == std::errc::result_out_of_range)
      throw make_error(path, where(index) + ": " + quote(tok) + " is out of range");
    if (ec != std::errc() || ptr != num.data() + num.size())
      throw make_error(path, where(index) + ": " + quote(tok) + " is not a number");
    if (std::isnan(d)) throw make_error(path, where(index) + ": value is NaN");
    if (std::isinf(d)) {
      if (!allow_infinite) throw make_error(path, where(index) + ": value is infinite");
    } else if (std::fabs(d) >= kFloatOverflow) {
      throw make_error(path, where(index) + ": " + quote(tok) + " is out of float32 range");
    }
    values.push_back(static_cast<float>(d));
  }
  if (count != expected)
    throw make_error(path, "value count mismatch: the header says " + header_desc + " = " +
                               std::to_string(expected) + " values, the file has " +
                               std::to_string(count));
  return values;
}

std::string format_float(float v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

class BufferedWriter {
 public:
  explicit BufferedWriter(const std::string& path) : w_(path) {}
  void put(const std::string& s) {
    buf_ += s;
    if (buf_.size() >= (1u << 20)) flush();
  }
  void put(char c) { buf_ += c; }
  void commit() {
    flush();
    w_.commit();
  }

 private:
  void flush() {
    w_.write(buf_);
    buf_.clear();
  }
  AtomicFileWriter w_;
  std::string buf_;
};

}  // namespace

TextDescriptor read_text_descriptor(const std::string& path) {
  const std::string text = read_whole_file(path);
  std::size_t start = 0;
  const auto dims = parse_header(path, text, "n h w", 3, start);
  TextDescriptor d;
  d.maps = dims[0];
  d.rows = dims[1];
  d.cols = dims[2];
  const std::string desc =
      std::to_string(d.maps) + " x " + std::to_string(d.rows) + " x " + std::to_string(d.cols);
  d.values = parse_values(path, text, start, d.maps * d.rows * d.cols, 0, false, desc);
  return d;
}

DescriptorMatrix read_text_descriptors(const std::vector<std::string>& files) {
  if (files.empty()) throw Error("text descriptors: no descriptor files given");
  TextDescriptor first = read_text_descriptor(files[0]);
  const std::size_t dims = first.values.size();
  auto m = DescriptorMatrix::floats(files.size(), dims);
  std::copy(first.values.begin(), first.values.end(), m.mutable_vec(0));
  auto header = [](const TextDescriptor& d) {
    return std::to_string(d.maps) + " " + std::to_string(d.rows) + " " + std::to_string(d.cols);
  };
  for (std::size_t i = 1; i < files.size(); ++i) {
    const TextDescriptor d = read_text_descriptor(files[i]);
    if (d.values.size() != dims)
      throw make_error(files[i], "has " + std::to_string(d.values.size()) + " values (header '" +
                                     header(d) + "'), but " + files[0] + " has " +
                                     std::to_string(dims) + " (header '" + header(first) +
                                     "'): all descriptors must have the same dimension");
    std::copy(d.values.begin(), d.values.end(), m.mutable_vec(i));
  }
  return m;
}

std::vector<std::string> list_text_descriptor_files(const std::string& folder,
                                                    const std::string& extension) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw make_error(folder, "not a folder");
  std::vector<std::pair<std::string, std::string>> found;  // name, full path
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.empty() || name[0] == '.') continue;
    if (name.size() <= extension.size() ||
        name.compare(name.size() - extension.size(), extension.size(), extension) != 0)
      continue;
    std::error_code ec2;
    if (!it->is_regular_file(ec2)) continue;
    found.emplace_back(name, it->path().string());
  }
  if (ec) throw make_error(folder, "cannot list the folder: " + ec.message());
  std::sort(found.begin(), found.end(),
            [](const auto& a, const auto& b) { return natural_less(a.first, b.first); });
  std::vector<std::string> paths;
  paths.reserve(found.size());
  for (auto& f : found) paths.push_back(std::move(f.second));
  return paths;
}

DescriptorMatrix read_text_descriptor_folder(const std::string& folder,
                                             const std::string& extension) {
  const auto files = list_text_descriptor_files(folder, extension);
  if (files.empty())
    throw make_error(folder, "no descriptor files (*" + extension + ") in the folder");
  return read_text_descriptors(files);
}

void write_text_descriptor(const std::string& path, const float* values, std::size_t maps,
                           std::size_t rows, std::size_t cols) {
  if (maps == 0 || rows == 0 || cols == 0)
    throw make_error(path, "cannot write a descriptor with a zero dimension");
  if (values == nullptr) throw make_error(path, "null data to write");
  BufferedWriter w(path);
  w.put(std::to_string(maps) + " " + std::to_string(rows) + " " + std::to_string(cols) + "\n");
  const std::size_t n = maps * rows * cols;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) w.put(' ');
    w.put(format_float(values[i]));
  }
  w.put('\n');
  w.commit();
}

FloatMatrix read_text_matrix(const std::string& path, bool allow_infinite) {
  const std::string text = read_whole_file(path);
  std::size_t start = 0;
  const auto dims = parse_header(path, text, "rows cols", 2, start);
  FloatMatrix m;
  m.rows = dims[0];
  m.cols = dims[1];
  m.values = parse_values(path, text, start, m.rows * m.cols, m.cols, allow_infinite,
                          std::to_string(m.rows) + " x " + std::to_string(m.cols));
  return m;
}

FloatMatrix read_text_matrix_no_header(const std::string& path, std::size_t rows, std::size_t cols,
                                       bool allow_infinite) {
  if (rows == 0 || cols == 0) throw make_error(path, "a matrix needs rows and columns");
  if (rows > std::numeric_limits<std::size_t>::max() / cols)
    throw make_error(path, "matrix dimensions too large");
  const std::string text = read_whole_file(path);
  FloatMatrix m;
  m.rows = rows;
  m.cols = cols;
  m.values = parse_values(path, text, 0, rows * cols, cols, allow_infinite,
                          std::to_string(rows) + " x " + std::to_string(cols) + " (given)");
  return m;
}

void write_text_matrix(const std::string& path, const float* data, std::size_t rows,
                       std::size_t cols) {
  if (rows == 0 || cols == 0) throw make_error(path, "cannot write a matrix with a zero dimension");
  if (data == nullptr) throw make_error(path, "null data to write");
  BufferedWriter w(path);
  w.put(std::to_string(rows) + " " + std::to_string(cols) + "\n");
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < cols; ++c) {
      if (c > 0) w.put(' ');
      w.put(format_float(data[r * cols + c]));
    }
    w.put('\n');
  }
  w.commit();
}

}  // namespace seqloc
