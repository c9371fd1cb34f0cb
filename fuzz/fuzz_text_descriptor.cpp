// The lazy-graph tools' one-text-file-per-image descriptors (io/text_descriptors.hpp).
#include "fuzz_util.hpp"
#include "io/text_descriptors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("descriptor.txt", data, size);
  fuzz::expect_only_seqloc_errors([&] { read_text_descriptor(path); });
  fuzz::expect_only_seqloc_errors([&] { read_text_descriptors({path, path}); });
  return 0;
}
