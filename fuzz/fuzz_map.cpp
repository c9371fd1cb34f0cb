// The files of a map on disk (maps/map_io.hpp), one target each: built with
// FUZZ_MAP_FILE = 0 (manifest.yaml), 1 (<seq>.frames.csv) or 2 (correspondences.csv). The
// input is parsed from memory by the parser load_map uses (maps/map_parse.hpp), against the
// manifest of a small valid map of two sequences; a frames file that parses is also made
// into a Sequence, whose checks come next in load_map. A whole load_map per input (files
// written, threads started) was ~100x slower: 10^5 executions took 17 minutes.
#include <string>

#include "fuzz_util.hpp"
#include "io/csv.hpp"
#include "maps/manifest.hpp"
#include "maps/map_io.hpp"
#include "maps/map_parse.hpp"

namespace {

using namespace seqloc;
using namespace seqloc::manifest;

// The manifest of a two-sequence map (4 frames each, one of them without a position, a
// sequence of images and one of descriptors) with 3 correspondences.
Manifest template_manifest() {
  Manifest m;
  m.metadata["name"] = "fuzz";
  m.descriptor = {{"kind", "binary"}, {"dims", "64"}, {"method", "external"},
                  {"channels", ""},   {"group", "1"}};
  m.positions = PositionFrame{PositionKind::Metric, 0, 0};
  for (int t = 0; t < 2; ++t) {
    ManifestSequence s;
    s.name = t == 0 ? "day" : "night";
    s.source = t == 0 ? SourceKind::Images : SourceKind::Descriptors;
    s.frames = 4;
    s.positions = 3;
    s.descriptors.name = s.name + ".npy";
    s.frames_file.name = s.name + ".frames.csv";
    m.sequences.push_back(s);
  }
  m.correspondences.name = "correspondences.csv";
  m.pairs = 3;
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Manifest m = template_manifest();
  std::string text(reinterpret_cast<const char*>(data), size);
#if FUZZ_MAP_FILE == 0
  fuzz::expect_only_seqloc_errors([&] {
    const Manifest read = parse_manifest(text, "map/manifest.yaml");
    spec_from_fields(read.descriptor, "map/manifest.yaml: descriptor");
  });
#elif FUZZ_MAP_FILE == 1
  for (const ManifestSequence& s : m.sequences)
    fuzz::expect_only_seqloc_errors([&] {
      CsvReader csv(s.frames_file.name, text, CsvReader::InMemory{});
      SequenceParts parts;
      parts.name = s.name;
      parts.source_kind = s.source;
      parts.descriptors = DescriptorMatrix::binary(s.frames, 64);
      map_parse::parse_frames(csv, s, parts);
      const Sequence seq(std::move(parts));
      (void)seq.known_positions();
    });
#else
  fuzz::expect_only_seqloc_errors([&] {
    CsvReader csv(m.correspondences.name, std::move(text), CsvReader::InMemory{});
    map_parse::parse_correspondences(csv, m);
  });
#endif
  return 0;
}
