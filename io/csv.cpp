#include "io/csv.hpp"

#include <charconv>
#include <cmath>
#include <cstring>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/error.hpp"

namespace seqloc {

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string_view trim(std::string_view s, bool tabs_are_space) {
  auto sp = [&](char c) { return c == ' ' || c == '\r' || (tabs_are_space && c == '\t'); };
  while (!s.empty() && sp(s.front())) s.remove_prefix(1);
  while (!s.empty() && sp(s.back())) s.remove_suffix(1);
  return s;
}

char detect_separator(std::string_view line) {
  std::size_t comma = 0, semi = 0, tab = 0;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    comma += c == ',';
    semi += c == ';';
    tab += c == '\t';
  }
  if (comma == 0 && semi == 0 && tab == 0) return 0;
  if (comma >= semi && comma >= tab) return ',';
  return semi >= tab ? ';' : '\t';
}

}  // namespace

CsvReader::CsvReader(const std::string& path) : path_(path) {
  // Regular files only (checked on the open descriptor; opened non-blocking so that a FIFO
  // does not hang the open).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw make_error(path, "cannot open the file");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw make_error(path, "not a regular file");
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  if (st.st_size >= (1 << 20)) {
    size_ = static_cast<std::size_t>(st.st_size);
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_SHARED | MAP_POPULATE, fd, 0);
    if (p != MAP_FAILED) {
      data_ = static_cast<const char*>(p);
      mapped_ = true;
      ::close(fd);
      return;
    }
  }
  // Small or not mappable: read it.
  std::string text;
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      ::close(fd);
      throw make_error(path, "cannot read the file");
    }
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  text_ = std::move(text);
  data_ = text_.data();
  size_ = text_.size();
}

CsvReader::CsvReader(const std::string& name, std::string text, InMemory)
    : path_(name), text_(std::move(text)) {
  data_ = text_.data();
  size_ = text_.size();
}

CsvReader::~CsvReader() {
  if (mapped_) ::munmap(const_cast<char*>(data_), size_);
}

bool CsvReader::next(std::vector<std::string_view>& fields) {
  fields.clear();
  const char* const file_end = data_ + size_;
  while (pos_ < size_) {
    const char* const start = data_ + pos_;
    line_ = next_line_;
    // One pass to the end of the line, splitting at the separator on the way: the common
    // case (no quotes) costs one look at every byte and nothing else.
    const char sep = detected_ && separator_ != 0 ? separator_ : '\n';
    bool quoted = false;
    const char* field = start;
    const char* p = start;
    for (; p < file_end && *p != '\n'; ++p) {
      const char c = *p;
      if (c == sep) {
        fields.push_back(trim(std::string_view(field, static_cast<std::size_t>(p - field)), false));
        field = p + 1;
      } else if (c == '"') {
        quoted = true;
        break;
      }
    }
    if (!quoted && detected_ && separator_ != 0) {
      fields.push_back(trim(std::string_view(field, static_cast<std::size_t>(p - field)), false));
      pos_ = p < file_end ? static_cast<std::size_t>(p - data_) + 1 : size_;
      ++next_line_;
      const std::string_view first = fields.front();
      if (fields.size() == 1 && first.empty()) {
        fields.clear();
        continue;  // blank line
      }
      if (!first.empty() && first.front() == '#') {
        fields.clear();
        continue;  // comment
      }
      return true;
    }
    fields.clear();
    // The general case: quotes (a quoted field may hold line breaks, so the record ends at
    // the first newline outside quotes), the first line, or space-separated files.
    const char* end = start;
    std::size_t breaks = 0;
    bool in = false;
    while (end < file_end) {
      if (*end == '"') in = !in;
      if (*end == '\n') {
        if (!in) break;
        ++breaks;
      }
      ++end;
    }
    pos_ = end < file_end ? static_cast<std::size_t>(end - data_) + 1 : size_;
    next_line_ += 1 + breaks;
    const std::string_view rec(start, static_cast<std::size_t>(end - start));
    const std::string_view content = trim(rec, true);
    if (content.empty() || content.front() == '#') continue;
    if (!detected_) {
      separator_ = detect_separator(rec);
      detected_ = true;
    }
    // Unescaped in a copy of the record: the file itself is read-only.
    std::string& copy = unquoted_.emplace_back(rec);
    split_quoted(copy.data(), copy.data() + copy.size(), fields);
    return true;
  }
  return false;
}

void CsvReader::split_quoted(char* p, char* const stop,
                             std::vector<std::string_view>& fields) const {
  // Quoted fields are unescaped into the same bytes (they only shrink).
  const bool spaces = separator_ == 0;
  while (true) {
    while (p < stop && (spaces ? is_space(*p) : (*p == ' ' || *p == '\r'))) ++p;
    if (spaces && p == stop) break;
    if (p < stop && *p == '"') {
      char* out = p;
      char* in = p + 1;
      const char* begin = out;
      while (in < stop) {
        if (*in == '"') {
          if (in + 1 < stop && in[1] == '"') {
            *out++ = '"';
            in += 2;
            continue;
          }
          ++in;
          break;
        }
        *out++ = *in++;
      }
      fields.emplace_back(begin, static_cast<std::size_t>(out - begin));
      while (in < stop && !(spaces ? is_space(*in) : *in == separator_)) ++in;  // junk
      p = in;
    } else {
      char* q = p;
      while (q < stop && !(spaces ? is_space(*q) : *q == separator_)) ++q;
      fields.push_back(trim(std::string_view(p, static_cast<std::size_t>(q - p)), spaces));
      p = q;
    }
    if (p >= stop) break;
    ++p;  // the separator
    if (!spaces && p == stop) {
      fields.emplace_back();  // a trailing separator: one more, empty field
      break;
    }
  }
}

std::string join_fields(const std::vector<std::string_view>& fields) {
  std::string line;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (k) line += ',';
    line += fields[k];
  }
  return line;
}

bool parse_double(std::string_view s, double& value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), value);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(value);
}

bool parse_size(std::string_view s, std::size_t& value) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), value);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

void append_double(std::string& out, double value) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, r.ptr);
}

void append_field(std::string& out, std::string_view field) {
  bool quote = !field.empty() && (field.front() == ' ' || field.back() == ' ');
  for (char c : field)
    quote = quote || c == ',' || c == '"' || c == '\n' || c == '\r' || c == ';' || c == '\t' ||
            c == '#';
  if (!quote) {
    out.append(field);
    return;
  }
  out.push_back('"');
  for (char c : field) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return r;
}

}  // namespace seqloc
