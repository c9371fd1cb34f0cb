#pragma once
// The results CSV, a contract other tools parse. Header:
//   query,sequence,frame,state,cost,lost,relocalized,evaluations,confidence
// query: 0-based query index; sequence: the map sequence's name (the matrix column space
// is one sequence named "matrix"); frame: 0-based frame within that sequence; both empty
// when the state is hidden ("no match"); state: real | hidden; cost: the node cost
// (after the configured normalisation); lost, relocalized: 0 | 1; evaluations: cost
// evaluations for this query; confidence: in [0, 1], how sure the answer (the match, or
// "no match" when hidden) is right, calibrated over a drive. The final-path file has the same columns; there lost,
// relocalized and evaluations are empty (they belong to the online answer). A frame that
// could not be read or described is a hidden row with cost, lost, relocalized,
// evaluations and confidence empty, in both files.
#include <cstdio>
#include <string>
#include <vector>

#include "engine/localizer.hpp"

namespace seqloc {

class ResultsWriter {
 public:
  // Writes to `path` ("-" = standard output); every line is flushed as written, so a
  // consumer can follow the file while the stream runs.
  ResultsWriter(const std::string& path, std::vector<std::string> sequence_names);
  ~ResultsWriter();
  ResultsWriter(const ResultsWriter&) = delete;
  ResultsWriter& operator=(const ResultsWriter&) = delete;

  void write(const LocalizeResult& r);
  void write(const PathEntry& e);
  // Query `query` could not be answered (an unreadable frame): a hidden row of empty values.
  void write_failed(std::size_t query);
  void close();

 private:
  std::string path_;
  std::vector<std::string> names_;
  std::FILE* file_ = nullptr;
  bool owned_ = false;
};

extern const char* const kResultsHeader;

// Reads a results CSV back (for tests and tools); throws naming the file and line.
struct ResultRow {
  std::size_t query = 0;
  std::string sequence;
  long long frame = -1;  // -1 when empty
  bool real = false;
  double cost = 0;
  double confidence = -1;  // -1 when empty
  bool failed = false;     // a frame that could not be answered (cost empty)
};
std::vector<ResultRow> read_results(const std::string& path);

}  // namespace seqloc
