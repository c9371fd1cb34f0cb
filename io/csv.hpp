#pragma once
// Small, fast CSV reading and writing: the one CSV reader of the libraries (the map's files,
// pose files, ground-truth sets, results files, synthetic poses).
//
// Reading loads the whole file and splits it in place: a million-frame map's frames file
// (~60 MB) must parse well inside the one-second load budget, which rules out a
// std::string per field or an istream per line. Fields are views into the buffer;
// RFC 4180 quotes ("a, b", "say ""x""") are undone in place. The separator is detected
// from the first line: ',' ';' or tab, whichever occurs most, else runs of spaces.
// Blank lines and lines starting with '#' are skipped; spaces around fields are trimmed.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace seqloc {

class CsvReader {
 public:
  // Throws seqloc::Error "<path>: cannot open" when the file cannot be read. A file of a
  // megabyte or more is memory-mapped read-only (measured: mapping a page-cached 50 MB file
  // and scanning it takes 60 ms, reading it into fresh memory 300 ms - the page faults of
  // the copy dominate); smaller ones are read. Fields stay valid while the reader lives.
  explicit CsvReader(const std::string& path);
  // Reads `text` (held by the reader) as if it were the file `name`: for bytes already in
  // memory (the fuzz targets give the parsers their input this way).
  struct InMemory {};
  CsvReader(const std::string& name, std::string text, InMemory);
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;
  // The next non-blank line's fields; false at the end of the file.
  bool next(std::vector<std::string_view>& fields);
  // 1-based line number of the line last returned.
  std::size_t line() const { return line_; }
  const std::string& path() const { return path_; }
  // "<path>:<line>" for messages.
  std::string where() const { return path_ + ":" + std::to_string(line_); }
  std::size_t file_bytes() const { return size_; }

 private:
  void split_quoted(char* p, char* stop, std::vector<std::string_view>& fields) const;

  std::string path_;
  std::string text_;                  // the file when read, not mapped
  const char* data_ = nullptr;        // text_.data() or the mapping
  std::deque<std::string> unquoted_;  // records with quotes, unescaped (stable storage)
  std::size_t size_ = 0;
  bool mapped_ = false;
  std::size_t pos_ = 0;
  std::size_t next_line_ = 1;
  std::size_t line_ = 0;
  char separator_ = 0;  // 0 = runs of spaces
  bool detected_ = false;
};

// The fields joined by ',' (to compare a header or quote a line in a message).
std::string join_fields(const std::vector<std::string_view>& fields);

// Strict number parsing: the whole field, finite; a leading '+' is allowed.
bool parse_double(std::string_view text, double& value);
bool parse_size(std::string_view text, std::size_t& value);

// Shortest text that reads back as exactly `value` (std::to_chars).
void append_double(std::string& out, double value);
// A field, quoted when it holds a separator, a quote, a line break or outer spaces.
void append_field(std::string& out, std::string_view field);

// Lower-case copy, for header matching.
std::string lower(std::string_view s);

}  // namespace seqloc
