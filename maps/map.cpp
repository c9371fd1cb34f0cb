#include "maps/map.hpp"

#include <algorithm>
#include <limits>

#include "features/pq.hpp"
#include "io/error.hpp"

namespace seqloc {

std::string to_string(SourceKind kind) {
  switch (kind) {
    case SourceKind::Images:
      return "images";
    case SourceKind::Video:
      return "video";
    case SourceKind::Descriptors:
      return "descriptors";
  }
  return "?";
}

void check_sequence_name(const std::string& name) {
  // The name becomes part of file names in the map folder and a CSV field, so it is kept
  // to characters that need neither quoting nor escaping anywhere.
  if (name.empty()) throw Error("a sequence needs a name");
  if (name[0] == '.') throw Error("sequence name '" + name + "' must not start with '.'");
  if (name.size() > 100) throw Error("sequence name '" + name + "' is longer than 100 characters");
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok)
      throw Error("sequence name '" + name + "' may only hold letters, digits, '_', '-' and '.'");
  }
}

Sequence::Sequence(SequenceParts p)
    : name_(std::move(p.name)),
      condition_(std::move(p.condition)),
      descriptors_(std::move(p.descriptors)),
      source_kind_(p.source_kind),
      video_(std::move(p.video)),
      sources_(std::move(p.sources)),
      skipped_(std::move(p.skipped)) {
  check_sequence_name(name_);
  const std::string where = "sequence '" + name_ + "'";
  const std::size_t n = descriptors_.rows();
  if (n == 0) throw make_error(where, "has no frames");
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw make_error(where, "has more than 2^32 - 1 frames");
  for (char c : condition_)
    if (c == '\n' || c == '\r') throw make_error(where, "condition label holds a line break");

  // Indices: strictly increasing; kept as first + step * row when they are.
  if (!p.indices.empty()) {
    if (p.indices.size() != n)
      throw make_error(where, std::to_string(p.indices.size()) + " frame indices for " +
                                  std::to_string(n) + " descriptor rows");
    for (std::size_t r = 1; r < n; ++r)
      if (p.indices[r] <= p.indices[r - 1])
        throw make_error(where, "frame indices must increase (row " + std::to_string(r) + ": " +
                                    std::to_string(p.indices[r]) + " after " +
                                    std::to_string(p.indices[r - 1]) + ")");
    index_first_ = p.indices[0];
    index_step_ = n > 1 ? p.indices[1] - p.indices[0] : 1;
    bool progression = true;
    for (std::size_t r = 0; r < n && progression; ++r)
      progression = p.indices[r] == index_first_ + index_step_ * r;
    if (!progression) {
      if (p.indices.back() > std::numeric_limits<std::uint32_t>::max())
        throw make_error(where, "frame index beyond 2^32 - 1");
      indices_.assign(p.indices.begin(), p.indices.end());
      index_first_ = 0;
      index_step_ = 1;
    }
  }

  // Optional columns: absent when nothing is known, so a drive without timestamps or
  // positions pays nothing for them.
  if (!p.timestamps.empty()) {
    if (p.timestamps.size() != n)
      throw make_error(where, std::to_string(p.timestamps.size()) + " timestamps for " +
                                  std::to_string(n) + " frames");
    bool any = false;
    for (double& t : p.timestamps) {
      if (!std::isfinite(t)) t = std::nan("");
      any = any || std::isfinite(t);
    }
    if (any) timestamps_ = std::move(p.timestamps);
  }
  if (!p.positions.empty()) {
    if (p.positions.size() != n)
      throw make_error(where, std::to_string(p.positions.size()) + " positions for " +
                                  std::to_string(n) + " frames");
    for (auto& pos : p.positions) {
      if (pos.known())
        ++known_positions_;
      else
        pos = Position{};
    }
    if (known_positions_ > 0) positions_ = std::move(p.positions);
  }
  switch (source_kind_) {
    case SourceKind::Images:
      if (sources_.size() != n)
        throw make_error(where, std::to_string(sources_.size()) + " image paths for " +
                                    std::to_string(n) + " frames");
      if (!video_.empty()) throw make_error(where, "image frames with a video file");
      break;
    case SourceKind::Video:
      if (video_.empty()) throw make_error(where, "video frames without a video file");
      if (!sources_.empty()) throw make_error(where, "video frames with image paths");
      break;
    case SourceKind::Descriptors:
      if (!sources_.empty() || !video_.empty())
        throw make_error(where, "descriptor-only frames with image or video sources");
      break;
  }
}

std::optional<std::size_t> Sequence::row_of_index(std::size_t index) const {
  if (indices_.empty()) {
    if (index < index_first_ || (index - index_first_) % index_step_ != 0) return std::nullopt;
    const std::size_t row = (index - index_first_) / index_step_;
    if (row >= size()) return std::nullopt;
    return row;
  }
  const auto it = std::lower_bound(indices_.begin(), indices_.end(), index);
  if (it == indices_.end() || *it != index) return std::nullopt;
  return static_cast<std::size_t>(it - indices_.begin());
}

std::string Sequence::source(std::size_t row) const {
  switch (source_kind_) {
    case SourceKind::Images:
      return sources_.at(row);
    case SourceKind::Video:
      return video_;
    case SourceKind::Descriptors:
      break;
  }
  return {};
}

Frame Sequence::frame(std::size_t row) const {
  if (row >= size())
    throw make_error(
        "sequence '" + name_ + "'",
        "frame " + std::to_string(row) + " out of range (" + std::to_string(size()) + " frames)");
  Frame f;
  f.row = row;
  f.index = index(row);
  if (has_timestamps() && std::isfinite(timestamps_[row])) f.timestamp = timestamps_[row];
  f.source = source(row);
  if (has_positions() && positions_[row].known()) f.position = positions_[row];
  return f;
}

std::size_t Sequence::metadata_bytes() const {
  std::size_t b = indices_.capacity() * sizeof(std::uint32_t) +
                  timestamps_.capacity() * sizeof(double) +
                  positions_.capacity() * sizeof(Position) + sources_.memory_bytes() +
                  name_.capacity() + condition_.capacity() + video_.capacity();
  for (const auto& s : skipped_) b += sizeof(BadImage) + s.path.capacity() + s.problem.capacity();
  return b;
}

// --- Map --------------------------------------------------------------------------------

Map::Map(DescriptorSpec spec, PositionFrame positions)
    : spec_(std::move(spec)), positions_(positions) {}

void Map::set_position_frame(const PositionFrame& frame) {
  if (frame == positions_) return;
  for (const auto& s : sequences_)
    if (s.has_positions())
      throw Error("the map's positions are already " + to_string(positions_.kind) +
                  "; they cannot become " + to_string(frame.kind));
  positions_ = frame;
}

std::optional<std::size_t> Map::find_sequence(const std::string& name) const {
  for (std::size_t t = 0; t < sequences_.size(); ++t)
    if (sequences_[t].name() == name) return t;
  return std::nullopt;
}

void Sequence::convert_descriptors(bool float16) {
  if (descriptors_.is_binary()) throw Error("sequence '" + name_ + "': binary codes have no float16 form");
  if (descriptors_.is_float16() == float16 && !descriptors_.is_pq()) return;
  descriptors_ = float16 ? descriptors_.to_float16() : descriptors_.to_float32();
  storage_.reset();
}

void Sequence::encode_pq(const std::shared_ptr<const PqCodebook>& codebook) {
  if (descriptors_.is_binary()) throw Error("sequence '" + name_ + "': binary codes have no PQ form");
  if (descriptors_.is_pq() &&
      (descriptors_.pq_codebook() == codebook || *descriptors_.pq_codebook() == *codebook))
    return;
  descriptors_ = pq_encode(descriptors_, codebook);
  storage_.reset();
}

void Map::set_float16(bool float16) {
  if (float16 == float16_) return;
  if (pq_ && float16)
    throw Error("float16 storage: this map stores PQ codes (set the PQ codebook to none first)");
  if (spec_.kind != DescriptorKind::Float)
    throw Error("float16 storage is for float descriptors; this map holds " +
                to_string(spec_.kind) + " " + std::to_string(spec_.dims));
  for (auto& s : sequences_) s.convert_descriptors(float16);
  float16_ = float16;
}

void Map::set_pq(std::shared_ptr<const PqCodebook> codebook) {
  if (codebook == pq_ || (codebook && pq_ && *codebook == *pq_)) return;
  if (spec_.kind != DescriptorKind::Float)
    throw Error("PQ storage is for float descriptors; this map holds " + to_string(spec_.kind) +
                " " + std::to_string(spec_.dims));
  if (codebook && codebook->dims() != spec_.dims)
    throw Error("PQ storage: the codebook is for float " + std::to_string(codebook->dims()) +
                " vectors, the map's are float " + std::to_string(spec_.dims));
  for (auto& s : sequences_) {
    if (codebook)
      s.encode_pq(codebook);
    else
      s.convert_descriptors(false);
  }
  pq_ = std::move(codebook);
  float16_ = false;
}

void Map::add_sequence(Sequence sequence) {
  const std::string where = "sequence '" + sequence.name() + "'";
  if (find_sequence(sequence.name()))
    throw make_error(where, "the map already has a sequence of that name");
  const DescriptorMatrix& d = sequence.descriptors();
  if (d.kind() != spec_.kind || d.dims() != spec_.dims)
    throw make_error(where, "descriptors are " + to_string(d.kind()) + " " +
                                std::to_string(d.dims()) + ", the map's are " +
                                to_string(spec_.kind) + " " + std::to_string(spec_.dims));
  // A new sequence takes the map's storage (float32, float16 or the map's PQ codes).
  const std::string storage = pq_ ? "pq" : float16_ ? "float16" : "float32";
  if (!d.is_binary() && (d.storage_name() != storage ||
                         (pq_ && d.pq_codebook() != pq_ && *d.pq_codebook() != *pq_))) {
    try {
      if (pq_)
        sequence.encode_pq(pq_);
      else
        sequence.convert_descriptors(float16_);
    } catch (const Error& e) {
      throw make_error(where, e.what());
    }
  }
  links_.add_sequence(sequence.size(), where.c_str());
  sequences_.push_back(std::move(sequence));
}

std::vector<Correspondence> Map::correspondences() const {
  std::vector<Correspondence> out;
  out.reserve(correspondence_count());
  for (FrameId a = 0; a < frame_count(); ++a)
    for (FrameId b : corresponding(a))
      if (a < b) out.push_back({ref(a), ref(b)});
  return out;
}

void Map::add_correspondences(const std::vector<Correspondence>& pairs) {
  // Pairs as one 64-bit key (low id << 32 | high id): sorting and de-duplicating them is
  // then one std::sort + std::unique, and the CSR rebuild a counting pass.
  std::vector<std::uint64_t> keys = links_.link_keys();
  keys.reserve(keys.size() + pairs.size());
  for (const auto& c : pairs) {
    for (const FrameRef& r : {c.a, c.b})
      if (r.sequence >= sequences_.size() || r.frame >= sequences_[r.sequence].size())
        throw Error("correspondence to frame " + std::to_string(r.frame) + " of sequence " +
                    std::to_string(r.sequence) + ", which the map does not have");
    if (c.a.sequence == c.b.sequence)
      throw Error("correspondence within one sequence ('" + sequences_[c.a.sequence].name() +
                  "' frames " + std::to_string(c.a.frame) + " and " + std::to_string(c.b.frame) +
                  "): correspondences relate different sequences");
    FrameId a = id(c.a), b = id(c.b);
    if (a > b) std::swap(a, b);
    keys.push_back((std::uint64_t{a} << 32) | b);
  }
  links_.set_links(std::move(keys));
}

std::size_t Map::metadata_bytes() const {
  std::size_t b = sequences_.capacity() * sizeof(Sequence) + links_.memory_bytes();
  for (const auto& s : sequences_) b += s.metadata_bytes();
  for (const auto& [k, v] : metadata_) b += k.capacity() + v.capacity() + 64;
  return b;
}

std::size_t Map::descriptor_bytes() const {
  std::size_t b = 0;
  for (const auto& s : sequences_) b += s.descriptors().size_bytes();
  return b;
}

}  // namespace seqloc
