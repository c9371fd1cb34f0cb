// Ground-truth matching-set CSVs (the Corridor format, engine/eval_truth.hpp).
#include "engine/eval_truth.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("truth.csv", data, size);
  fuzz::expect_only_seqloc_errors([&] { truth_from_csv(path, 0, 100, 0); });
  fuzz::expect_only_seqloc_errors([&] { truth_from_csv(path, 0, 100, 50); });
  return 0;
}
