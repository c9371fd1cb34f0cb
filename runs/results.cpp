#include "runs/results.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "io/csv.hpp"
#include "io/error.hpp"
#include "io/file_input.hpp"

namespace seqloc {

const char* const kResultsHeader = "query,sequence,frame,state,cost,lost,relocalized,evaluations,confidence";

ResultsWriter::ResultsWriter(const std::string& path, std::vector<std::string> sequence_names)
    : path_(path), names_(std::move(sequence_names)) {
  if (path == "-") {
    file_ = stdout;
  } else {
    file_ = std::fopen(path.c_str(), "w");
    if (!file_) throw make_error(path, std::string("cannot write: ") + std::strerror(errno));
    owned_ = true;
  }
  std::fprintf(file_, "%s\n", kResultsHeader);
  std::fflush(file_);
}

ResultsWriter::~ResultsWriter() {
  if (owned_ && file_) std::fclose(file_);
}

void ResultsWriter::close() {
  if (owned_ && file_) {
    if (std::fclose(file_) != 0) {
      file_ = nullptr;
      throw make_error(path_, "write failed (disk full?)");
    }
  }
  file_ = nullptr;
}

void ResultsWriter::write(const LocalizeResult& r) {
  if (r.matched)
    std::fprintf(file_, "%zu,%s,%u,real,%.6g,%d,%d,%zu,%.4f\n", r.query,
                 names_.at(r.match.sequence).c_str(), r.match.frame, r.cost, r.lost ? 1 : 0,
                 r.relocalized ? 1 : 0, r.evaluations, r.confidence);
  else
    std::fprintf(file_, "%zu,,,hidden,%.6g,%d,%d,%zu,%.4f\n", r.query, r.cost, r.lost ? 1 : 0,
                 r.relocalized ? 1 : 0, r.evaluations, r.confidence);
  if (std::fflush(file_) != 0) throw make_error(path_, "write failed (disk full?)");
}

void ResultsWriter::write(const PathEntry& e) {
  if (e.real)
    std::fprintf(file_, "%zu,%s,%u,real,%.6g,,,,%.4f\n", e.query,
                 names_.at(e.match.sequence).c_str(), e.match.frame, e.cost, e.confidence);
  else
    std::fprintf(file_, "%zu,,,hidden,%.6g,,,,%.4f\n", e.query, e.cost, e.confidence);
  if (std::fflush(file_) != 0) throw make_error(path_, "write failed (disk full?)");
}

void ResultsWriter::write_failed(std::size_t query) {
  std::fprintf(file_, "%zu,,,hidden,,,,,\n", query);
  if (std::fflush(file_) != 0) throw make_error(path_, "write failed (disk full?)");
}

std::vector<ResultRow> read_results(const std::string& path) {
  CsvReader csv(path);  // regular files only; "<path>: cannot open the file"
  std::vector<std::string_view> f;
  if (!csv.next(f) || csv.line() != 1 || join_fields(f) != kResultsHeader)
    throw make_error(path, std::string("line 1: expected the header ") + kResultsHeader);
  std::vector<ResultRow> rows;
  while (csv.next(f)) {
    const std::string line = join_fields(f);
    while (f.size() < 9) f.emplace_back();
    auto text = [&](std::size_t k) { return std::string(f[k]); };
    try {
      if (f.size() > 9) throw std::invalid_argument("fields");
      ResultRow r;
      std::size_t query = 0;
      if (!parse_size(f[0], query)) throw std::invalid_argument("query");
      r.query = query;
      r.sequence = text(1);
      r.frame = f[2].empty() ? -1 : std::stoll(text(2));
      if (f[3] != "real" && f[3] != "hidden") throw std::invalid_argument("state");
      r.real = f[3] == "real";
      r.failed = f[4].empty();
      if (r.failed && r.real) throw std::invalid_argument("cost");
      // std::stod: a cost may be written as inf (printf's %g of an infinite cost).
      r.cost = r.failed ? 0.0 : std::stod(text(4));
      r.confidence = f[8].empty() ? -1.0 : std::stod(text(8));
      rows.push_back(r);
    } catch (const std::exception&) {
      throw make_error(path, "line " + std::to_string(csv.line()) + ": not a results row: " + line);
    }
  }
  return rows;
}

}  // namespace seqloc
