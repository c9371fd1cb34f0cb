// Config YAML: every section reader (descriptor:, localizer:, map:, fabmap:).
#include "engine/localizer_config.hpp"
#include "fabmap/config.hpp"
#include "features/descriptor_config.hpp"
#include "fuzz_util.hpp"
#include "maps/map_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("config.yaml", data, size);
  fuzz::expect_only_seqloc_errors([&] { load_localizer_config(path); });
  fuzz::expect_only_seqloc_errors([&] { load_descriptor_config(path); });
  fuzz::expect_only_seqloc_errors([&] { load_map_config(path); });
  fuzz::expect_only_seqloc_errors([&] { fabmap::load_fabmap_config(path); });
  fuzz::expect_only_seqloc_errors([&] { read_ldb_selection(path); });
  return 0;
}
