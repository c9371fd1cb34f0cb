// Ground-truth matching-set CSVs (the Corridor format, eval/eval_truth.hpp).
#include "eval/eval_truth.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("truth.csv", data, size);
  // (queries = 0, where the largest index sizes the table up to 10^7, has its unit test; here
  // it would make most executions allocate hundreds of MB.)
  fuzz::expect_only_seqloc_errors([&] { truth_from_csv(path, 0, 100, 1000); });
  fuzz::expect_only_seqloc_errors([&] { truth_from_csv(path, 0, 100, 50); });
  return 0;
}
