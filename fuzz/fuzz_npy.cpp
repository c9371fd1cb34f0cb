// .npy descriptors and matrices (io/npy.hpp), copied and memory-mapped.
#include "fuzz_util.hpp"
#include "io/npy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("input.npy", data, size);
  fuzz::expect_only_seqloc_errors([&] { read_npy_header(path); });
  fuzz::expect_only_seqloc_errors([&] { read_npy_descriptors(path); });
  fuzz::expect_only_seqloc_errors([&] {
    NpyReadOptions o;
    o.memory_map = true;
    o.bits = 256;
    read_npy_descriptors(path, o);
  });
  fuzz::expect_only_seqloc_errors([&] { read_npy_float_matrix(path, size % 2 == 0); });
  return 0;
}
