#include "maps/manifest.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>

#include <yaml-cpp/yaml.h>

#include "features/descriptor_config.hpp"
#include "io/csv.hpp"
#include "io/error.hpp"
#include "io/file_input.hpp"
#include "io/yaml_fields.hpp"
#include "maps/map_io.hpp"

namespace fs = std::filesystem;

namespace seqloc::manifest {

namespace {

using yaml::check_keys;
using yaml::require;

template <typename T>
T get(const YAML::Node& node, const char* key, const std::string& where, const char* expected) {
  return yaml::scalar<T>(node, key, where, expected);
}

// `n` is the entry's node, `w` names it in messages.
ManifestFile read_file_entry(const YAML::Node& n, const std::string& w,
                             const std::vector<std::string>& keys = {"file", "bytes", "crc32"}) {
  check_keys(n, w, keys);
  ManifestFile f;
  f.name = get<std::string>(n, "file", w, "a file name");
  if (f.name.empty() || f.name.find('/') != std::string::npos || f.name[0] == '.')
    throw make_error(w + ".file", "'" + f.name + "' is not a plain file name in the map folder");
  f.bytes = get<std::uint64_t>(n, "bytes", w, "a size in bytes");
  const std::string crc = get<std::string>(n, "crc32", w, "8 hex digits");
  char* end = nullptr;
  const unsigned long v = std::strtoul(crc.c_str(), &end, 16);
  if (crc.size() != 8 || end != crc.c_str() + crc.size())
    throw make_error(w + ".crc32", "'" + crc + "' is not 8 hex digits");
  f.crc32 = static_cast<std::uint32_t>(v);
  return f;
}

SourceKind parse_source(const std::string& s, const std::string& where) {
  if (s == "images") return SourceKind::Images;
  if (s == "video") return SourceKind::Video;
  if (s == "descriptors") return SourceKind::Descriptors;
  throw make_error(where, "source '" + s + "': expected images, video or descriptors");
}

}  // namespace

namespace {
Manifest parse_manifest_fields(const std::string& text, const std::string& path);
}  // namespace

Manifest read_manifest(const std::string& dir) {
  const std::string path = (fs::path(dir) / kManifest).string();
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw make_error(dir, "no such map folder");
  if (!fs::is_directory(dir, ec)) throw make_error(dir, "not a map folder (a map is a directory)");
  if (!fs::exists(path, ec)) throw make_error(dir, "not a seqloc map: no manifest.yaml in it");
  return parse_manifest(read_regular_file(path, "map manifest"), path);
}

Manifest parse_manifest(const std::string& text, const std::string& path) {
  // yaml-cpp's own conversions (a list where a string belongs...) throw YAML exceptions:
  // they are this file's problem, named as such (found by fuzzing).
  try {
    return parse_manifest_fields(text, path);
  } catch (const YAML::Exception& e) {
    throw make_error(path, std::string("not a valid manifest: ") + e.what());
  }
}

namespace {
Manifest parse_manifest_fields(const std::string& text, const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw make_error(path, std::string("not valid YAML: ") + e.what());
  }
  check_unique_keys(root, path);
  if (!root.IsMap()) throw make_error(path, "expected a mapping at the top level");
  // Format and version first, so that a newer map is refused with the right reason
  // rather than with a complaint about a key this version does not know.
  const std::string format = get<std::string>(root, "format", path, "seqloc-map");
  if (format != kFormat)
    throw make_error(path,
                     "format '" + format + "' is not a seqloc map (expected " + kFormat + ")");
  const int version = get<int>(root, "format_version", path, "a whole number");
  if (version != kMapFormatVersion && version != kMapFormatVersionFloat16 &&
      version != kMapFormatVersionPq)
    throw make_error(path, "format_version " + std::to_string(version) +
                               ", but this seqloc reads only versions " +
                               std::to_string(kMapFormatVersion) + ", " +
                               std::to_string(kMapFormatVersionFloat16) + " and " +
                               std::to_string(kMapFormatVersionPq));
  Manifest m;
  if (version == kMapFormatVersionPq) {
    check_keys(root, path,
               {"format", "format_version", "metadata", "descriptor", "descriptor_storage",
                "pq_codebook", "positions", "sequences", "correspondences"});
    const std::string storage = get<std::string>(root, "descriptor_storage", path, "pq");
    if (storage != "pq")
      throw make_error(path + ": descriptor_storage",
                       "'" + storage + "': format_version 3 stores PQ codes");
    const std::string pw = path + ": pq_codebook";
    const YAML::Node pq = require(root, "pq_codebook", path);
    m.pq_codebook = read_file_entry(pq, pw, {"file", "bytes", "crc32", "subquantizers"});
    m.pq_subquantizers = get<std::size_t>(pq, "subquantizers", pw, "a count of blocks");
    if (m.pq_subquantizers == 0) throw make_error(pw + ".subquantizers", "must be at least 1");
    m.pq = true;
  } else if (version == kMapFormatVersionFloat16) {
    check_keys(root, path,
               {"format", "format_version", "metadata", "descriptor", "descriptor_storage",
                "positions", "sequences", "correspondences"});
    const std::string storage = get<std::string>(root, "descriptor_storage", path, "float16");
    if (storage != "float16")
      throw make_error(path + ": descriptor_storage",
                       "'" + storage + "': format_version 2 stores float16 descriptors");
    m.float16 = true;
  } else {
    check_keys(root, path,
               {"format", "format_version", "metadata", "descriptor", "positions", "sequences",
                "correspondences"});
  }
  const YAML::Node meta = require(root, "metadata", path);
  if (!meta.IsMap()) throw make_error(path + ": metadata", "expected a mapping of keys");
  for (const auto& kv : meta) {
    const std::string key = kv.first.as<std::string>();
    if (!kv.second.IsScalar())
      throw make_error(path + ": metadata." + key, "expected a single value");
    m.metadata[key] = kv.second.as<std::string>();
  }
  const YAML::Node desc = require(root, "descriptor", path);
  if (!desc.IsMap()) throw make_error(path + ": descriptor", "expected a mapping of keys");
  for (const auto& kv : desc) {
    const std::string key = kv.first.as<std::string>();
    if (!kv.second.IsScalar())
      throw make_error(path + ": descriptor." + key, "expected a single value");
    m.descriptor.emplace_back(key, kv.second.as<std::string>());
  }

  const std::string pw = path + ": positions";
  const YAML::Node pos = require(root, "positions", path);
  const std::string kind = get<std::string>(pos, "kind", pw, "none, metric or latlon");
  if (kind == "none" || kind == "metric") {
    check_keys(pos, pw, {"kind"});
    m.positions.kind = kind == "none" ? PositionKind::None : PositionKind::Metric;
  } else if (kind == "latlon") {
    check_keys(pos, pw, {"kind", "origin_lat", "origin_lon"});
    m.positions.kind = PositionKind::LatLon;
    m.positions.origin_lat = get<double>(pos, "origin_lat", pw, "degrees");
    m.positions.origin_lon = get<double>(pos, "origin_lon", pw, "degrees");
  } else {
    throw make_error(pw + ".kind", "'" + kind + "': expected none, metric or latlon");
  }

  const YAML::Node seqs = require(root, "sequences", path);
  if (!seqs.IsSequence() || seqs.size() == 0)
    throw make_error(path + ": sequences", "expected a non-empty list");
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    const std::string w = path + ": sequences[" + std::to_string(i) + "]";
    const YAML::Node s = seqs[i];
    ManifestSequence q;
    q.source = parse_source(get<std::string>(s, "source", w, "images, video or descriptors"),
                            w + ".source");
    if (q.source == SourceKind::Video)
      check_keys(s, w,
                 {"name", "condition", "source", "video", "frames", "positions", "descriptors",
                  "frames_file", "skipped"});
    else
      check_keys(s, w,
                 {"name", "condition", "source", "frames", "positions", "descriptors",
                  "frames_file", "skipped"});
    q.name = get<std::string>(s, "name", w, "a name");
    try {
      check_sequence_name(q.name);
    } catch (const Error& e) {
      throw make_error(w + ".name", e.what());
    }
    q.condition = get<std::string>(s, "condition", w, "a label (may be empty)");
    if (q.source == SourceKind::Video) q.video = get<std::string>(s, "video", w, "a video path");
    q.frames = get<std::size_t>(s, "frames", w, "a frame count");
    q.positions = get<std::size_t>(s, "positions", w, "a count of known positions");
    q.descriptors = read_file_entry(require(s, "descriptors", w), w + ".descriptors");
    q.frames_file = read_file_entry(require(s, "frames_file", w), w + ".frames_file");
    const YAML::Node sk = require(s, "skipped", w);
    if (!sk.IsSequence()) throw make_error(w + ".skipped", "expected a list (may be empty)");
    for (std::size_t k = 0; k < sk.size(); ++k) {
      const std::string kw = w + ".skipped[" + std::to_string(k) + "]";
      check_keys(sk[k], kw, {"index", "path", "problem"});
      q.skipped.push_back({get<std::size_t>(sk[k], "index", kw, "an input index"),
                           get<std::string>(sk[k], "path", kw, "a path"),
                           get<std::string>(sk[k], "problem", kw, "a message")});
    }
    for (const auto& other : m.sequences)
      if (other.name == q.name) throw make_error(w + ".name", "'" + q.name + "' appears twice");
    m.sequences.push_back(std::move(q));
  }
  const std::string cw = path + ": correspondences";
  const YAML::Node corr = require(root, "correspondences", path);
  m.correspondences = read_file_entry(corr, cw, {"file", "bytes", "crc32", "pairs"});
  m.pairs = get<std::size_t>(corr, "pairs", cw, "a count");
  return m;
}


void emit_file(YAML::Emitter& out, const char* key, const ManifestFile& f) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "file" << YAML::Value << f.name;
  out << YAML::Key << "bytes" << YAML::Value << f.bytes;
  out << YAML::Key << "crc32" << YAML::Value << YAML::DoubleQuoted << hex32(f.crc32);
  out << YAML::EndMap;
}

std::string double_text(double v) {
  std::string s;
  append_double(s, v);
  return s;
}

}  // namespace

std::string manifest_text(const Manifest& m, const std::string& where) {
  YAML::Emitter out;
  out << YAML::Comment("seqloc map: descriptors (.npy), frames and correspondences (CSV)");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "format_version" << YAML::Value
      << (m.pq ? kMapFormatVersionPq : m.float16 ? kMapFormatVersionFloat16 : kMapFormatVersion);
  if (m.float16) out << YAML::Key << "descriptor_storage" << YAML::Value << "float16";
  if (m.pq) {
    out << YAML::Key << "descriptor_storage" << YAML::Value << "pq";
    out << YAML::Key << "pq_codebook" << YAML::Value << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "file" << YAML::Value << m.pq_codebook.name;
    out << YAML::Key << "bytes" << YAML::Value << m.pq_codebook.bytes;
    out << YAML::Key << "crc32" << YAML::Value << YAML::DoubleQuoted << hex32(m.pq_codebook.crc32);
    out << YAML::Key << "subquantizers" << YAML::Value << m.pq_subquantizers;
    out << YAML::EndMap;
  }
  out << YAML::Key << "metadata" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : m.metadata) out << YAML::Key << k << YAML::Value << v;
  out << YAML::EndMap;
  out << YAML::Key << "descriptor" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : m.descriptor)
    out << YAML::Key << k << YAML::Value << YAML::DoubleQuoted << v;
  out << YAML::EndMap;
  out << YAML::Key << "positions" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "kind" << YAML::Value << to_string(m.positions.kind);
  if (m.positions.kind == PositionKind::LatLon) {
    out << YAML::Key << "origin_lat" << YAML::Value << double_text(m.positions.origin_lat);
    out << YAML::Key << "origin_lon" << YAML::Value << double_text(m.positions.origin_lon);
  }
  out << YAML::EndMap;
  out << YAML::Key << "sequences" << YAML::Value << YAML::BeginSeq;
  for (const ManifestSequence& s : m.sequences) {
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << s.name;
    out << YAML::Key << "condition" << YAML::Value << YAML::DoubleQuoted << s.condition;
    out << YAML::Key << "source" << YAML::Value << to_string(s.source);
    if (s.source == SourceKind::Video) out << YAML::Key << "video" << YAML::Value << s.video;
    out << YAML::Key << "frames" << YAML::Value << s.frames;
    out << YAML::Key << "positions" << YAML::Value << s.positions;
    emit_file(out, "descriptors", s.descriptors);
    emit_file(out, "frames_file", s.frames_file);
    out << YAML::Key << "skipped" << YAML::Value;
    if (s.skipped.empty()) out << YAML::Flow;
    out << YAML::BeginSeq;
    for (const auto& b : s.skipped) {
      out << YAML::Flow << YAML::BeginMap;
      out << YAML::Key << "index" << YAML::Value << b.index;
      out << YAML::Key << "path" << YAML::Value << b.path;
      out << YAML::Key << "problem" << YAML::Value << b.problem;
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "correspondences" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "file" << YAML::Value << m.correspondences.name;
  out << YAML::Key << "bytes" << YAML::Value << m.correspondences.bytes;
  out << YAML::Key << "crc32" << YAML::Value << YAML::DoubleQuoted
      << hex32(m.correspondences.crc32);
  out << YAML::Key << "pairs" << YAML::Value << m.pairs;
  out << YAML::EndMap;
  out << YAML::EndMap;
  if (!out.good())
    throw make_error(where, std::string("cannot write the manifest: ") + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

}  // namespace seqloc::manifest
