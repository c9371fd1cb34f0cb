// The files of a map on disk (maps/map_io.hpp), one target each: built with
// FUZZ_MAP_FILE = 0 (manifest.yaml), 1 (<seq>.frames.csv) or 2 (correspondences.csv). The
// input replaces that file of a small valid map; for the CSVs the manifest is rewritten with
// the input's size (checksums are off), so the parser behind the size check is reached.
#include <fstream>

#include "fuzz_util.hpp"
#include "maps/manifest.hpp"
#include "maps/map_io.hpp"

namespace {

using namespace seqloc;
using namespace seqloc::manifest;

Map template_map() {
  DescriptorSpec s;
  s.kind = DescriptorKind::Binary;
  s.dims = 64;
  s.method = "external";
  Map map(s, PositionFrame{PositionKind::Metric, 0, 0});
  map.metadata()["name"] = "fuzz";
  for (std::uint32_t t = 0; t < 2; ++t) {
    SequenceParts p;
    p.name = t == 0 ? "day" : "night";
    p.descriptors = DescriptorMatrix::binary(4, 64);
    p.indices = {0, 1, 2, 4};
    p.timestamps = {0.0, 0.1, 0.2, 0.4};
    p.positions = {{0, 0}, {1, 0}, {2, 0}, {}};
    p.source_kind = SourceKind::Images;
    p.sources = PathPool::build(std::vector<std::string>{"/d/f0.png", "/d/f1.png", "/d/f2.png",
                                                         "/d/f4.png"});
    map.add_sequence(Sequence(std::move(p)));
  }
  map.add_correspondences({{{0, 0}, {1, 0}}, {{0, 1}, {1, 1}}, {{0, 2}, {1, 3}}});
  return map;
}

struct Template {
  std::string dir;
  Manifest manifest;
  std::string manifest_text;
};

const Template& get_template() {
  static const Template t = [] {
    Template t;
    t.dir = (fuzz::work_dir() / "map").string();
    save_map(template_map(), t.dir);
    t.manifest = read_manifest(t.dir);
    std::ifstream in(t.dir + "/" + kManifest);
    t.manifest_text.assign(std::istreambuf_iterator<char>(in), {});
    return t;
  }();
  return t;
}

void write(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  using namespace seqloc::manifest;
  const Template& t = get_template();
  LoadMapOptions o;
  o.verify_checksums = false;
#if FUZZ_MAP_FILE == 0
  write(t.dir + "/" + kManifest, data, size);
  fuzz::expect_only_seqloc_errors([&] { read_manifest(t.dir); });
  fuzz::expect_only_seqloc_errors([&] { load_map(t.dir, o); });
  write(t.dir + "/" + kManifest, reinterpret_cast<const std::uint8_t*>(t.manifest_text.data()),
        t.manifest_text.size());
#else
  Manifest m = t.manifest;
  ManifestFile& f = FUZZ_MAP_FILE == 1 ? m.sequences[0].frames_file : m.correspondences;
  const std::string path = t.dir + "/" + f.name;
  std::ifstream in(path, std::ios::binary);
  const std::string original((std::istreambuf_iterator<char>(in)), {});
  write(path, data, size);
  f.bytes = size;
  const std::string text = manifest_text(m, t.dir);
  write(t.dir + "/" + kManifest, reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
  fuzz::expect_only_seqloc_errors([&] { load_map(t.dir, o); });
  write(path, reinterpret_cast<const std::uint8_t*>(original.data()), original.size());
  write(t.dir + "/" + kManifest, reinterpret_cast<const std::uint8_t*>(t.manifest_text.data()),
        t.manifest_text.size());
#endif
  return 0;
}
