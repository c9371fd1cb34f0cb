#pragma once
// The multi-sequence map (paper 001, section III-B): reference sequences - drives of the
// same area at different times, of any length and shape, not synchronised - their
// descriptors, what is known of where each frame was taken, and the in-reference
// correspondences M(j, t): for frame j of sequence t, the frames of other sequences that
// show the same place.
//
// Memory. A map of a million frames must cost < 64 bytes per frame beyond descriptors,
// so a sequence stores its frames as columns, not as structs with strings:
//   frame index   nothing when the indices are first + step * row (every image, every
//                 k-th video frame), else 4 bytes
//   timestamp     8 bytes, only in sequences where some timestamp is known
//   position      16 bytes (two doubles: input metres survive a round trip exactly),
//                 only in sequences where some position is known
//   source path   4 bytes + the characters that differ between paths (PathPool)
// and the map stores M(j, t) as one compressed sparse row (CSR) table over map-wide
// frame ids: 4 bytes of offset per frame, 4 bytes per correspondence entry, plus a
// 2-byte sequence number per frame that turns an entry back into (t', j') in O(1).
// (The CSR rows of one sequence are contiguous: it is the per-sequence CSR tables laid
// end to end.) bench map measures the total.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "features/describer.hpp"
#include "features/frame_links.hpp"
#include "features/frame_ref.hpp"
#include "io/descriptor_matrix.hpp"
#include "io/position.hpp"
#include "maps/path_pool.hpp"

namespace seqloc {

// FrameId (a frame's number within the whole map: the frames of sequence 0, then of
// sequence 1, ...), Span and the correspondence table are features/frame_links.hpp's.
// FrameRef (sequence t, row j of that sequence) is features/frame_ref.hpp's, shared with graph/.

// Two frames of different sequences that show the same place.
struct Correspondence {
  FrameRef a;
  FrameRef b;
  friend bool operator==(const Correspondence& x, const Correspondence& y) {
    return x.a == y.a && x.b == y.b;
  }
  friend bool operator<(const Correspondence& x, const Correspondence& y) {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  }
};

// Position (metres, NaN = unknown) and PositionKind are io/position.hpp's (a recording's
// frames carry them).
struct PositionFrame {
  PositionKind kind = PositionKind::None;
  double origin_lat = 0.0;  // degrees, LatLon only
  double origin_lon = 0.0;
  friend bool operator==(const PositionFrame& a, const PositionFrame& b) {
    return a.kind == b.kind && a.origin_lat == b.origin_lat && a.origin_lon == b.origin_lon;
  }
};

// Where a sequence's frames came from.
enum class SourceKind : std::uint8_t {
  Images,       // one image file per frame
  Video,        // frame `index` of one video file
  Descriptors,  // only a descriptor file (no images known)
};
std::string to_string(SourceKind kind);

// One frame, assembled on demand from a sequence's columns.
struct Frame {
  std::size_t row = 0;              // descriptor row in the sequence
  std::size_t index = 0;            // number in its source: image list position or video frame
  std::optional<double> timestamp;  // seconds
  std::string source;               // image path, or the video file
  std::optional<Position> position;
};

// Everything a Sequence is made of, as plain columns. Optional columns are empty or have
// one entry per descriptor row.
struct SequenceParts {
  std::string name;       // letters, digits, '_', '-', '.'; not starting with '.'
  std::string condition;  // free label, e.g. "winter", "night"; may be empty
  DescriptorMatrix descriptors;
  std::vector<std::size_t> indices;  // strictly increasing; empty = 0, 1, 2, ...
  std::vector<double> timestamps;    // NaN = unknown
  std::vector<Position> positions;   // !known() = unknown
  SourceKind source_kind = SourceKind::Descriptors;
  std::string video;              // Video only
  PathPool sources;               // Images only: one path per row
  std::vector<BadImage> skipped;  // images left out of the build (index = input index)
};

// Where a loaded sequence's files are, so that saving the map again can hard-link them
// instead of rewriting them (map_io.hpp).
struct StoredFile {
  std::string path;
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;
};
struct SequenceStorage {
  StoredFile descriptors;
  StoredFile frames;
};

class Sequence {
 public:
  // Validates the parts (throws seqloc::Error naming the sequence and the problem).
  explicit Sequence(SequenceParts parts);
  Sequence(Sequence&&) noexcept = default;
  Sequence& operator=(Sequence&&) noexcept = default;

  const std::string& name() const { return name_; }
  const std::string& condition() const { return condition_; }
  std::size_t size() const { return descriptors_.rows(); }
  const DescriptorMatrix& descriptors() const { return descriptors_; }

  std::size_t index(std::size_t row) const {
    return indices_.empty() ? index_first_ + index_step_ * row : indices_[row];
  }
  // Row of the frame with source number `index`, if any (O(1) or O(log n)).
  std::optional<std::size_t> row_of_index(std::size_t index) const;
  bool has_timestamps() const { return !timestamps_.empty(); }
  double timestamp(std::size_t row) const {
    return timestamps_.empty() ? std::nan("") : timestamps_[row];
  }
  bool has_positions() const { return !positions_.empty(); }
  Position position(std::size_t row) const {
    return positions_.empty() ? Position{} : positions_[row];
  }
  std::size_t known_positions() const { return known_positions_; }
  SourceKind source_kind() const { return source_kind_; }
  const std::string& video() const { return video_; }
  const PathPool& sources() const { return sources_; }
  // Image path (Images), the video file (Video), or "" (Descriptors).
  std::string source(std::size_t row) const;
  const std::vector<BadImage>& skipped() const { return skipped_; }
  Frame frame(std::size_t row) const;

  // Heap bytes of everything but the descriptors.
  std::size_t metadata_bytes() const;

  // Float descriptors to float16 (true) or float32 (false) storage; a no-op when already
  // so. The stored files no longer match, so storage() is dropped (the next save writes).
  void convert_descriptors(bool float16);
  // Float descriptors as PQ codes of `codebook` (features/pq.hpp: pq_encode; PQ codes of
  // another codebook are decoded first); a no-op when already so. Drops storage().
  void encode_pq(const std::shared_ptr<const PqCodebook>& codebook);

  // Set by load_map only: the files this sequence was read from (never changed in place).
  const std::optional<SequenceStorage>& storage() const { return storage_; }
  void set_storage(SequenceStorage storage) { storage_ = std::move(storage); }

 private:
  std::string name_;
  std::string condition_;
  DescriptorMatrix descriptors_;
  std::size_t index_first_ = 0;
  std::size_t index_step_ = 1;
  std::vector<std::uint32_t> indices_;  // empty when first + step * row
  std::vector<double> timestamps_;
  std::vector<Position> positions_;
  std::size_t known_positions_ = 0;
  SourceKind source_kind_ = SourceKind::Descriptors;
  std::string video_;
  PathPool sources_;
  std::vector<BadImage> skipped_;
  std::optional<SequenceStorage> storage_;
};

// Throws seqloc::Error unless `name` is usable as a sequence name (and file name part).
void check_sequence_name(const std::string& name);

class Map {
 public:
  explicit Map(DescriptorSpec spec, PositionFrame positions = {});
  Map(Map&&) noexcept = default;
  Map& operator=(Map&&) noexcept = default;

  const DescriptorSpec& descriptor_spec() const { return spec_; }
  const PositionFrame& position_frame() const { return positions_; }
  // Allowed while no sequence has a position, or to the same frame.
  void set_position_frame(const PositionFrame& frame);

  // Free-form: "name", "created", "seqloc_version", "modified", anything else.
  std::map<std::string, std::string>& metadata() { return metadata_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

  std::size_t sequence_count() const { return sequences_.size(); }
  const Sequence& sequence(std::size_t t) const { return sequences_.at(t); }
  const std::vector<Sequence>& sequences() const { return sequences_; }
  std::optional<std::size_t> find_sequence(const std::string& name) const;
  std::size_t frame_count() const { return links_.frame_count(); }

  FrameId id(std::size_t t, std::size_t j) const { return links_.id(t, j); }
  FrameId id(FrameRef r) const { return links_.id(r); }
  FrameRef ref(FrameId id) const { return links_.ref(id); }
  // First map-wide id of sequence t (t = sequence_count() gives frame_count()).
  FrameId first_id(std::size_t t) const { return links_.first_id(t); }

  // M(j, t): ids of the frames of other sequences showing the same place as frame j of
  // sequence t, ascending; ref() turns each into (t', j'). O(1).
  Span<FrameId> corresponding(std::size_t t, std::size_t j) const {
    return corresponding(id(t, j));
  }
  Span<FrameId> corresponding(FrameId id) const { return links_.corresponding(id); }
  // The table behind id(), ref() and corresponding(); the search reads it in place.
  const FrameLinks& links() const { return links_; }
  // Pairs (each once, a < b).
  std::size_t correspondence_count() const { return links_.pair_count(); }
  std::vector<Correspondence> correspondences() const;

  // Float descriptors stored as float16 (half the memory and file size; costs decode them,
  // map_io.hpp has the format). Setting it converts every sequence (float maps only, else
  // throws); add_sequence converts a new sequence to the map's storage.
  bool float16() const { return float16_; }
  void set_float16(bool float16);
  // Float descriptors stored as PQ codes of one codebook (features/pq.hpp: about D / M
  // times smaller than float32; costs decode them, candidate scans cost the codes as they
  // are). Setting a codebook encodes every sequence; null decodes them back to float32
  // (the centroids: the quantization is not undone). add_sequence encodes a new sequence
  // with the map's codebook. Not with float16 (throws).
  const std::shared_ptr<const PqCodebook>& pq() const { return pq_; }
  void set_pq(std::shared_ptr<const PqCodebook> codebook);

  // Appends a sequence (its frames have no correspondences yet). Throws when the name is
  // taken, the descriptors are not of this map's kind and size, or the map would exceed
  // 2^32 - 1 frames or 65535 sequences.
  void add_sequence(Sequence sequence);
  // Adds pairs (either order; duplicates and already known pairs are ignored). Throws for
  // a frame out of range or a pair within one sequence.
  void add_correspondences(const std::vector<Correspondence>& pairs);

  // Heap bytes of everything but the descriptors (sequences' columns and M).
  std::size_t metadata_bytes() const;
  std::size_t descriptor_bytes() const;

 private:
  DescriptorSpec spec_;
  PositionFrame positions_;
  bool float16_ = false;
  std::shared_ptr<const PqCodebook> pq_;
  std::map<std::string, std::string> metadata_;
  std::vector<Sequence> sequences_;
  FrameLinks links_;  // ids of every sequence's frames and M
};

}  // namespace seqloc
