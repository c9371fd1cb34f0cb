// Config YAML: every section reader (descriptor:, localizer:, map:, fabmap:) and the LDB
// selection reader. The file is read and parsed once (load_yaml_file: type and size checks,
// YAML, duplicate keys) and its root fed to each reader; each load_* function is exactly
// load_yaml_file + its *_from_root, so this covers them at a sixth of the cost of six
// parses per input (yaml-cpp under ASan was 5/6 of the time: 316 executions a second).
#include "engine/localizer_config.hpp"
#include "fabmap/config.hpp"
#include "features/descriptor_config.hpp"
#include "fuzz_util.hpp"
#include "maps/map_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("config.yaml", data, size);
  YAML::Node root;
  bool parsed = false;
  fuzz::expect_only_seqloc_errors([&] {
    root = load_yaml_file(path, "config file");
    parsed = true;
  });
  if (!parsed) return 0;
  fuzz::expect_only_seqloc_errors([&] { localizer_config_from_root(root, path); });
  fuzz::expect_only_seqloc_errors([&] { descriptor_config_from_root(root, path); });
  fuzz::expect_only_seqloc_errors([&] { map_config_from_root(root, path); });
  fuzz::expect_only_seqloc_errors([&] { fabmap::fabmap_config_from_root(root, path); });
  fuzz::expect_only_seqloc_errors([&] { ldb_selection_from_root(root, path); });
  return 0;
}
