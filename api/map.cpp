#include "seqloc/map.hpp"

#include <cmath>
#include <cstring>
#include <ctime>

#include "api/convert.hpp"
#include "io/error.hpp"
#include "maps/build.hpp"
#include "maps/correspondences.hpp"
#include "maps/map.hpp"
#include "maps/map_io.hpp"
#include "seqloc/version.hpp"

namespace seqloc::api {

namespace {

const seqloc::Map& checked(const std::shared_ptr<const seqloc::Map>& m) {
  if (!m) throw Error("map: empty (a moved-from map)");
  return *m;
}

void check_sequence_index(const seqloc::Map& m, std::size_t t) {
  if (t >= m.sequence_count())
    throw Error("map: sequence " + std::to_string(t) + " out of range (the map has " +
                std::to_string(m.sequence_count()) + ")");
}

// The rows of one input sequence as the engine's matrix: wrapped when the layout allows
// (owner given, binary rows 8-byte aligned), else copied; floats must be finite.
DescriptorMatrix engine_rows(const DescriptorArray& a, const std::string& where) {
  if (a.rows == 0) throw make_error(where, "no descriptors");
  if (a.dims == 0) throw make_error(where, "descriptors of size 0");
  if (!a.data) throw make_error(where, "no descriptor data");
  if (a.kind == DescriptorKind::Float) {
    const float* f = static_cast<const float*>(a.data);
    for (std::size_t i = 0; i < a.rows * a.dims; ++i)
      if (!std::isfinite(f[i]))
        throw make_error(where, "row " + std::to_string(i / a.dims) + ", value " +
                                    std::to_string(i % a.dims) + " is NaN or infinite");
    if (a.owner) return DescriptorMatrix::wrap_floats(f, a.rows, a.dims, a.owner);
    DescriptorMatrix m = DescriptorMatrix::floats(a.rows, a.dims);
    std::memcpy(m.mutable_vec(0), f, a.rows * a.dims * sizeof(float));
    return m;
  }
  const std::size_t words = (a.dims + 63) / 64;
  const auto* bytes = static_cast<const unsigned char*>(a.data);
  // Bits past `dims` in a row's last word must be zero (the .npy layout's padding).
  if (a.dims % 64 != 0) {
    const std::uint64_t pad = ~std::uint64_t{0} << (a.dims % 64);
    for (std::size_t r = 0; r < a.rows; ++r) {
      std::uint64_t last;
      std::memcpy(&last, bytes + (r * words + words - 1) * 8, 8);
      if (last & pad)
        throw make_error(where, "row " + std::to_string(r) + " has bits set past bit " +
                                    std::to_string(a.dims) + " (padding must be zero)");
    }
  }
  if (a.owner && reinterpret_cast<std::uintptr_t>(a.data) % alignof(std::uint64_t) == 0)
    return DescriptorMatrix::wrap_binary(static_cast<const std::uint64_t*>(a.data), a.rows,
                                         a.dims, a.owner);
  DescriptorMatrix m = DescriptorMatrix::binary(a.rows, a.dims);
  std::memcpy(m.mutable_code(0), bytes, a.rows * words * 8);
  return m;
}

std::string utc_now() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

BuildOptions build_options(const BuildSettings& s, double radius) {
  BuildOptions o;
  o.correspondences = parse_correspondence_rule(s.correspondences);
  o.radius_m = radius;
  o.skip_unreadable = s.skip_unreadable;
  return o;
}

}  // namespace

Map::Map(std::shared_ptr<const seqloc::Map> map) : map_(std::move(map)) {}

Map Map::load(const std::string& dir, bool verify_checksums) {
  LoadMapOptions o;
  o.verify_checksums = verify_checksums;
  return Map(std::make_shared<const seqloc::Map>(load_map(dir, o)));
}

Map Map::build(const Config& config, const std::vector<DriveInput>& drives,
               const BuildSettings& settings) {
  const LocalizerConfig e = to_engine(config);
  const BuildOptions o = build_options(settings, config.correspondence_radius_m);
  std::vector<seqloc::DriveInput> in;
  bool all_descriptors = !drives.empty();
  for (const DriveInput& d : drives) {
    seqloc::DriveInput x;
    x.name = d.name;
    x.condition = d.condition;
    x.path = d.path;
    x.poses = d.poses;
    x.video_step = d.video_step;
    all_descriptors = all_descriptors && drive_input_kind(d.path) == "descriptors";
    in.push_back(std::move(x));
  }
  // Drives of .npy descriptors only: a map of external descriptors (as build-map --external).
  if (all_descriptors) return Map(std::make_shared<const seqloc::Map>(build_external_map(in, o)));
  const Describer describer(e.descriptor);
  return Map(std::make_shared<const seqloc::Map>(build_map(describer, in, o)));
}

Map Map::from_descriptors(const std::vector<SequenceInput>& sequences,
                          const BuildSettings& settings, double radius) {
  if (sequences.empty()) throw Error("map: no sequences given");
  const DescriptorArray& first = sequences[0].descriptors;
  const DescriptorKind kind = first.kind;
  const std::size_t dims = first.dims;
  const BuildOptions o = build_options(settings, radius);
  const bool any_positions = [&] {
    for (const auto& s : sequences)
      if (!s.positions.empty()) return true;
    return false;
  }();
  PositionFrame frame;
  if (any_positions) frame.kind = PositionKind::Metric;
  auto map = std::make_shared<seqloc::Map>(
      external_descriptor_spec(kind == DescriptorKind::Binary ? seqloc::DescriptorKind::Binary
                                                              : seqloc::DescriptorKind::Float,
                               dims),
      frame);
  std::vector<std::size_t> added;
  for (const SequenceInput& s : sequences) {
    const std::string where = "sequence '" + s.name + "'";
    if (s.descriptors.kind != kind || s.descriptors.dims != dims)
      throw make_error(where, "descriptors of another kind or size than the first sequence's");
    SequenceParts p;
    p.name = s.name;
    p.condition = s.condition;
    p.descriptors = engine_rows(s.descriptors, where);
    if (!s.positions.empty()) {
      if (s.positions.size() != s.descriptors.rows)
        throw make_error(where, std::to_string(s.positions.size()) + " positions for " +
                                    std::to_string(s.descriptors.rows) + " descriptors");
      for (const Position& q : s.positions) p.positions.push_back({q.x, q.y});
    }
    p.source_kind = SourceKind::Descriptors;
    try {
      added.push_back(map->sequence_count());
      map->add_sequence(Sequence(std::move(p)));
    } catch (const Error& e) {
      throw make_error(where, e.what());
    }
  }
  map->add_correspondences(correspondences_for(*map, added, o.correspondences, o.radius_m));
  map->metadata()["created"] = utc_now();
  map->metadata()["seqloc_version"] = SEQLOC_VERSION_STRING;
  return Map(std::shared_ptr<const seqloc::Map>(std::move(map)));
}

void Map::save(const std::string& dir, bool replace) const {
  SaveMapOptions o;
  o.replace = replace;
  save_map(checked(map_), dir, o);
}

std::size_t Map::sequence_count() const { return checked(map_).sequence_count(); }
std::string Map::sequence_name(std::size_t t) const {
  check_sequence_index(checked(map_), t);
  return map_->sequence(t).name();
}
std::string Map::sequence_condition(std::size_t t) const {
  check_sequence_index(checked(map_), t);
  return map_->sequence(t).condition();
}
std::size_t Map::sequence_size(std::size_t t) const {
  check_sequence_index(checked(map_), t);
  return map_->sequence(t).size();
}
std::size_t Map::frame_count() const { return checked(map_).frame_count(); }
std::size_t Map::correspondence_count() const { return checked(map_).correspondence_count(); }
DescriptorKind Map::descriptor_kind() const {
  return checked(map_).descriptor_spec().kind == seqloc::DescriptorKind::Binary
             ? DescriptorKind::Binary
             : DescriptorKind::Float;
}
std::size_t Map::descriptor_dims() const { return checked(map_).descriptor_spec().dims; }
std::string Map::descriptor_summary() const { return checked(map_).descriptor_spec().summary(); }
bool Map::external_descriptors() const {
  return checked(map_).descriptor_spec().method == "external";
}
std::optional<Position> Map::position(std::size_t t, std::size_t j) const {
  check_sequence_index(checked(map_), t);
  const Sequence& s = map_->sequence(t);
  if (j >= s.size())
    throw Error("map: frame " + std::to_string(j) + " out of range (sequence '" + s.name() +
                "' has " + std::to_string(s.size()) + ")");
  const seqloc::Position p = s.position(j);
  if (!p.known()) return std::nullopt;
  return Position{p.x, p.y};
}
DescriptorArray Map::descriptors(std::size_t t) const {
  check_sequence_index(checked(map_), t);
  const DescriptorMatrix& d = map_->sequence(t).descriptors();
  if (!d.is_binary() && !d.is_float32())
    throw Error("map: sequence '" + map_->sequence(t).name() + "' stores " + d.storage_name() +
                " descriptors (a " + d.storage_name() +
                " map); the API's arrays are float32 or packed codes");
  DescriptorArray a;
  a.kind = d.is_binary() ? DescriptorKind::Binary : DescriptorKind::Float;
  a.data = d.data();
  a.rows = d.rows();
  a.dims = d.dims();
  a.owner = map_;
  return a;
}

}  // namespace seqloc::api
