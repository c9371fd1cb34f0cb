// The lazy-graph tools' "rows cols" text matrices (io/text_descriptors.hpp).
#include "fuzz_util.hpp"
#include "io/text_descriptors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("matrix.txt", data, size);
  fuzz::expect_only_seqloc_errors([&] { read_text_matrix(path); });
  fuzz::expect_only_seqloc_errors([&] { read_text_matrix_no_header(path, 3, 4, true); });
  return 0;
}
