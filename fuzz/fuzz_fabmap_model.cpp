// FAB-MAP model files (fabmap/model.hpp; OpenCV FileStorage YAML).
#include "fabmap/model.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("model.fabmap", data, size);
  fuzz::expect_only_seqloc_errors([&] { fabmap::FabMapModel::load(path); });
  return 0;
}
