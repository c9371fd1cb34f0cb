#pragma once
// The manifest of a map directory (map_io.hpp describes the whole format): its model,
// strict reading (every key present, no unknown key, the version checked first) and
// writing. Internal to maps/: map_io.cpp is its one user.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "io/checksum.hpp"  // hex32
#include "maps/map.hpp"

namespace seqloc::manifest {

inline constexpr const char* kManifest = "manifest.yaml";
inline constexpr const char* kFormat = "seqloc-map";

// One data file: name in the map folder, size, CRC32.
struct ManifestFile {
  std::string name;
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;
};

struct ManifestSequence {
  std::string name;
  std::string condition;
  SourceKind source = SourceKind::Descriptors;
  std::string video;
  std::size_t frames = 0;
  std::size_t positions = 0;
  ManifestFile descriptors;
  ManifestFile frames_file;
  std::vector<BadImage> skipped;
};

struct Manifest {
  std::map<std::string, std::string> metadata;
  std::vector<std::pair<std::string, std::string>> descriptor;
  PositionFrame positions;
  std::vector<ManifestSequence> sequences;
  ManifestFile correspondences;
  std::size_t pairs = 0;
  bool float16 = false;  // descriptor_storage: float16 (format_version 2)
  // descriptor_storage: pq (format_version 3): the codebook file, [M * 256, D / M] float32.
  bool pq = false;
  std::size_t pq_subquantizers = 0;
  ManifestFile pq_codebook;
};

// Reads MAP/manifest.yaml; throws seqloc::Error naming the file and key.
Manifest read_manifest(const std::string& dir);
// The manifest in `text`; `path` names it in messages.
Manifest parse_manifest(const std::string& text, const std::string& path);

// The manifest as YAML text; `where` names the map in messages.
std::string manifest_text(const Manifest& manifest, const std::string& where);

}  // namespace seqloc::manifest
