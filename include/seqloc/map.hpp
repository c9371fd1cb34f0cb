#pragma once
// seqloc public API: a multi-sequence map - reference drives of one area, their
// descriptors, positions where known and the correspondences between drives. Loaded from a
// map folder (`seqloc build-map`'s), built from image folders / lists / videos with a
// Config's describer, or built in code from descriptor arrays. A Map is a cheap handle:
// copies share one read-only map, and a Localizer keeps the map it was made with alive.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "seqloc/config.hpp"

namespace seqloc {
class Map;  // the engine's map (not part of the public API)
}

namespace seqloc::api {

// Metres in the map's frame (as the pose CSV or the image names gave them).
struct Position {
  double x = 0;
  double y = 0;
};

enum class DescriptorKind { Binary, Float };

// Descriptors in memory, one row each: binary codes as packed bytes (bit k in byte k/8,
// bit k%8, least significant first; `row_bytes` = 8 * ceil(bits / 64)), or float32 vectors.
// `owner` keeps `data` alive; when set, the map wraps the rows without copying them (binary
// rows need 8-byte alignment for that, else they are copied).
struct DescriptorArray {
  DescriptorKind kind = DescriptorKind::Binary;
  const void* data = nullptr;
  std::size_t rows = 0;
  std::size_t dims = 0;  // bits (binary) or floats
  std::shared_ptr<const void> owner;
};

// One reference drive given in code.
struct SequenceInput {
  std::string name;       // letters, digits, '_', '-', '.'
  std::string condition;  // free label, e.g. "winter"
  DescriptorArray descriptors;
  std::vector<Position> positions;  // empty, or one per row (NaN = unknown)
};

// One recorded drive on disk for Map::build: an image folder, a text list of image paths,
// a video file, or a .npy of descriptors; optional pose CSV.
struct DriveInput {
  std::string name;
  std::string path;
  std::string condition;
  std::string poses;
  std::size_t video_step = 1;
};

// How a build relates drives: "positions" (within Config::correspondence_radius_m),
// "index" (frame k of one drive is frame k of every other), or "none".
struct BuildSettings {
  std::string correspondences = "positions";
  bool skip_unreadable = false;  // leave unreadable images out instead of failing
};

class Map {
 public:
  // A map folder; a corrupt, truncated or other-version map is refused naming the file.
  static Map load(const std::string& dir, bool verify_checksums = true);
  // Describes the drives' images with config.descriptor on every core.
  static Map build(const Config& config, const std::vector<DriveInput>& drives,
                   const BuildSettings& settings = {});
  // Descriptors computed elsewhere (descriptor method "external": a Localizer on it takes
  // query descriptors, not images). Correspondences from positions when given.
  static Map from_descriptors(const std::vector<SequenceInput>& sequences,
                              const BuildSettings& settings = {},
                              double correspondence_radius_m = 25.0);

  // Atomic (temporary folder, then swapped in); `replace` allows an existing map at `dir`.
  void save(const std::string& dir, bool replace = false) const;

  std::size_t sequence_count() const;
  std::string sequence_name(std::size_t sequence) const;
  std::string sequence_condition(std::size_t sequence) const;
  std::size_t sequence_size(std::size_t sequence) const;
  std::size_t frame_count() const;
  std::size_t correspondence_count() const;
  DescriptorKind descriptor_kind() const;
  std::size_t descriptor_dims() const;
  // "ldb 256 bits (even256), channels grey, group 1"
  std::string descriptor_summary() const;
  bool external_descriptors() const;
  // Where frame `frame` of `sequence` was taken, when known.
  std::optional<Position> position(std::size_t sequence, std::size_t frame) const;
  // The descriptors of a sequence, read-only (valid while this map lives).
  DescriptorArray descriptors(std::size_t sequence) const;

  // The engine's map (for code inside seqloc).
  const seqloc::Map& engine_map() const { return *map_; }
  std::shared_ptr<const seqloc::Map> shared() const { return map_; }
  explicit Map(std::shared_ptr<const seqloc::Map> map);

 private:
  std::shared_ptr<const seqloc::Map> map_;
};

}  // namespace seqloc::api
