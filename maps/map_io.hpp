#pragma once
// A map on disk: one directory.
//
//   MAP/manifest.yaml             format + version, metadata, descriptor spec (every field
//                                 of DescriptorSpec::fields()), position frame, and per
//                                 sequence: name, condition, source, frame and position
//                                 counts, skipped images, and for every data file its name,
//                                 size in bytes and CRC32
//   MAP/<seq>.descriptors.npy     the descriptors, one row per frame (io/npy.hpp:
//                                 '|u1' packed codes, '<f4', or '<f2' in a float16 map;
//                                 numpy.load reads it), loaded memory-mapped
//   MAP/<seq>.frames.csv          index,timestamp,source,x,y (empty = unknown; x/y metres in
//                                 the map's local frame; doubles in shortest round-trip form)
//   MAP/correspondences.csv       sequence,frame,other_sequence,other_frame - each pair once,
//                                 frames as rows of their sequence
//
// Saving is atomic: the whole directory is written as MAP/../.MAP.tmp-XXXXXX (files
// fsync'ed, manifest last) and renamed to MAP. An existing map is swapped out in one step
// with renameat2(RENAME_EXCHANGE), then removed; where the file system cannot exchange, it
// is renamed aside (.MAP.old-XXXXXX), the new one renamed in, and the old one removed - a
// crash between those two renames leaves both complete maps on disk, never a mixed one.
// A failure at any point removes the temporary directory and leaves MAP as it was.
// Sequences loaded from the map being replaced are hard-linked into the new directory
// instead of rewritten (files are never changed in place, so sharing them is safe), which
// makes `map add` cost the new drive, not the whole map.
//
// Only one process writes a map at a time (maps/map_lock.hpp); a save first removes the
// temporary folders of earlier interrupted saves of the same map that no live process holds.
// A load reads every file through one open handle of the folder, so a save swapping in a new
// version meanwhile cannot give it a mix of two versions: when the folder it read was
// replaced and removed under it, the load starts again on the new one.
//
// A float16 map (Map::float16(), `build-map --float16`) stores float descriptors as IEEE
// binary16 and loads them so (half the memory of float32; the costs decode them); every
// sequence of it is float16 - a sequence added to it is converted (rounded to nearest).
//
// Loading checks, in order: the manifest (format, version - another version is refused -,
// every key present, no unknown key), the descriptor spec against the one the caller asks
// for (the message names the differing field), every data file's size (always) and CRC32
// (unless verify_checksums is off), then the contents: npy shape and code length, CSV header,
// row counts and every number. Errors name the file (and line) and the problem.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "io/checksum.hpp"
#include "maps/map.hpp"
#include "maps/map_lock.hpp"

namespace seqloc {

// Version 1: binary or float32 descriptors. Version 2 (written only for float16 maps, so that
// every other map stays readable by older seqloc, which refuses version 2 by its number):
// the same plus the top-level key `descriptor_storage: float16` and '<f2' descriptor files.
// Version 3 (PQ maps only, `build-map --pq M`): `descriptor_storage: pq`, a top-level
// `pq_codebook: {file, bytes, crc32, subquantizers}` naming pq_codebook.npy ('<f4',
// [M * 256, D / M]: block-major centroids, io/pq_codebook.hpp) and uint8 [N, M] descriptor
// files of codes.
inline constexpr int kMapFormatVersion = 1;
inline constexpr int kMapFormatVersionFloat16 = 2;
inline constexpr int kMapFormatVersionPq = 3;
// The version a map is written in.
class Map;
int map_format_version(const Map& map);

struct LoadMapOptions {
  bool verify_checksums = true;  // false skips the CRC32 pass, never the size checks
  bool memory_map = true;        // descriptors mapped read-only instead of copied
  // When set, a map whose descriptor spec differs is refused.
  const DescriptorSpec* expected_spec = nullptr;
};

Map load_map(const std::string& dir, const LoadMapOptions& options = {});

struct SaveMapOptions {
  // Replace an existing map at `dir` (a directory that is not a seqloc map is never
  // replaced). Without it, an existing `dir` is an error.
  bool replace = false;
  // The writer lock of `dir` (maps/map_lock.hpp) when the caller took it before loading
  // the map it changes (read-modify-write, e.g. `map add`); without it save_map takes the
  // lock itself for the save (waiting for another writer).
  const MapWriteLock* lock = nullptr;
};

// Saving over an existing map keeps the files with kAttachmentExtension in its folder (a
// FAB-MAP model trained for the map, `seqloc fabmap train --out MAP/NAME.fabmap`).
inline constexpr const char* kAttachmentExtension = ".fabmap";
void save_map(const Map& map, const std::string& dir, const SaveMapOptions& options = {});

// The inverse of DescriptorSpec::fields(); throws naming `where` and the field.
DescriptorSpec spec_from_fields(const std::vector<std::pair<std::string, std::string>>& fields,
                                const std::string& where);

// One data file of a saved map, as the manifest lists it.
struct MapFile {
  std::string name;
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;
};
// The files of the map at `dir` (manifest first), read from its manifest only.
std::vector<MapFile> map_files(const std::string& dir);

// file_crc32 (the files' CRC32 as the manifest records it): io/checksum.hpp.

}  // namespace seqloc
