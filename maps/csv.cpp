#include "maps/csv.hpp"

#include <charconv>
#include <cmath>
#include <fstream>

#include "features/error.hpp"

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
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw make_error(path, "cannot open the file");
  const std::streamoff size = in.tellg();
  if (size < 0) throw make_error(path, "cannot read the file");
  text_.resize(static_cast<std::size_t>(size));
  in.seekg(0);
  if (!in.read(text_.data(), size)) throw make_error(path, "cannot read the file");
}

bool CsvReader::next(std::vector<std::string_view>& fields) {
  fields.clear();
  while (pos_ < text_.size()) {
    // One record. A quoted field may hold line breaks, so the record ends at the first
    // newline outside quotes.
    const std::size_t start = pos_;
    std::size_t end = start;
    bool quoted = false;
    std::size_t breaks = 0;
    while (end < text_.size()) {
      const char c = text_[end];
      if (c == '"') quoted = !quoted;
      if (c == '\n') {
        if (!quoted) break;
        ++breaks;
      }
      ++end;
    }
    pos_ = end < text_.size() ? end + 1 : end;
    line_ = next_line_;
    next_line_ += 1 + breaks;
    std::string_view rec(text_.data() + start, end - start);
    const std::string_view content = trim(rec, true);
    if (content.empty() || content.front() == '#') continue;
    if (!detected_) {
      separator_ = detect_separator(rec);
      detected_ = true;
    }
    // Split in place; quoted fields are unescaped into the same bytes (they only shrink).
    char* p = text_.data() + start;
    char* const stop = text_.data() + end;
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
    return true;
  }
  return false;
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
