#include "maps/map_io.hpp"

#include <fcntl.h>
#include <stdio.h>  // renameat2, RENAME_EXCHANGE (glibc >= 2.28)
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <unordered_map>

#include <opencv2/core/utility.hpp>


#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/error.hpp"
#include "io/npy.hpp"
#include "io/parallel.hpp"
#include "maps/manifest.hpp"
#include "maps/map_lock.hpp"
#include "maps/map_parse.hpp"

namespace fs = std::filesystem;

namespace seqloc {

using namespace manifest;

namespace {

constexpr const char* kCorrespondences = "correspondences.csv";
constexpr const char* kPqCodebookFile = "pq_codebook.npy";
constexpr const char* kFramesHeader = "index,timestamp,source,x,y";
constexpr const char* kCorrHeader = "sequence,frame,other_sequence,other_frame";

// --- checksums and file helpers -----------------------------------------------------------

void fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;  // best effort: the files themselves are already synced
  ::fsync(fd);
  ::close(fd);
}

// A temporary directory beside the target, removed unless released.
class TempDir {
 public:
  TempDir(const fs::path& parent, const std::string& name) {
    std::string tmpl = (parent / ("." + name + ".tmp-XXXXXX")).string();
    if (::mkdtemp(tmpl.data()) == nullptr)
      throw make_error(
          (parent / name).string(),
          std::string("cannot create a temporary folder beside it: ") + std::strerror(errno));
    ::chmod(tmpl.c_str(), 0755);  // mkdtemp makes 0700; a map is no secret
    path_ = tmpl;
  }
  ~TempDir() {
    if (!path_.empty()) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  void release() { path_.clear(); }
  void reset(fs::path p) { path_ = std::move(p); }

 private:
  fs::path path_;
};

// Writes a text file in chunks (a million-frame CSV never exists as one string), and
// returns its size and CRC32.
class CsvFileWriter {
 public:
  explicit CsvFileWriter(const std::string& path) : path_(path), writer_(path) {
    buf_.reserve(kChunk + 4096);
  }
  std::string& buffer() { return buf_; }
  void maybe_flush() {
    if (buf_.size() >= kChunk) flush();
  }
  ManifestFile commit(const std::string& name) {
    flush();
    writer_.commit();
    return {name, bytes_, crc_};
  }

 private:
  static constexpr std::size_t kChunk = 1 << 20;
  void flush() {
    writer_.write(buf_.data(), buf_.size());
    crc_ = crc32_update(crc_, buf_.data(), buf_.size());
    bytes_ += buf_.size();
    buf_.clear();
  }
  std::string path_;
  AtomicFileWriter writer_;
  std::string buf_;
  std::uint64_t bytes_ = 0;
  std::uint32_t crc_ = 0;
};

void append_uint(std::string& out, std::size_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

ManifestFile write_frames(const Sequence& s, const fs::path& dir, const std::string& name) {
  CsvFileWriter w((dir / name).string());
  std::string& b = w.buffer();
  b.append(kFramesHeader).push_back('\n');
  std::string scratch;
  const PathPool& pool = s.sources();
  for (std::size_t r = 0; r < s.size(); ++r) {
    append_uint(b, s.index(r));
    b.push_back(',');
    const double t = s.timestamp(r);
    if (std::isfinite(t)) append_double(b, t);
    b.push_back(',');
    if (s.source_kind() == SourceKind::Images) {
      scratch.assign(pool.prefix()).append(pool.middle(r)).append(pool.suffix());
      append_field(b, scratch);
    }
    b.push_back(',');
    const Position p = s.position(r);
    if (p.known()) {
      append_double(b, p.x);
      b.push_back(',');
      append_double(b, p.y);
    } else {
      b.push_back(',');
    }
    b.push_back('\n');
    w.maybe_flush();
  }
  return w.commit(name);
}

ManifestFile write_correspondences(const Map& map, const fs::path& dir) {
  CsvFileWriter w((dir / kCorrespondences).string());
  std::string& b = w.buffer();
  b.append(kCorrHeader).push_back('\n');
  for (FrameId a = 0; a < map.frame_count(); ++a) {
    for (FrameId c : map.corresponding(a)) {
      if (c < a) continue;
      const FrameRef ra = map.ref(a), rc = map.ref(c);
      b.append(map.sequence(ra.sequence).name()).push_back(',');
      append_uint(b, ra.frame);
      b.push_back(',');
      b.append(map.sequence(rc.sequence).name()).push_back(',');
      append_uint(b, rc.frame);
      b.push_back('\n');
    }
    w.maybe_flush();
  }
  return w.commit(kCorrespondences);
}

// Links a loaded sequence's file into the new directory when it is still the file that
// was loaded (same size); false when it is not there or links are not possible.
bool link_stored(const StoredFile& stored, const fs::path& to) {
  std::error_code ec;
  if (stored.path.empty() || fs::file_size(stored.path, ec) != stored.bytes || ec) return false;
  return ::link(stored.path.c_str(), to.c_str()) == 0;
}

// Moves `from` to `to`, replacing an existing map at `to` (see the header for why this way).
void swap_into_place(TempDir& from, const fs::path& to, bool exists) {
  const fs::path parent = to.has_parent_path() ? to.parent_path() : fs::path(".");
  if (!exists) {
    if (std::rename(from.path().c_str(), to.c_str()) != 0)
      throw make_error(to.string(), std::string("cannot rename the new map into place: ") +
                                        std::strerror(errno));
    from.release();
    fsync_dir(parent);
    return;
  }
  if (::renameat2(AT_FDCWD, from.path().c_str(), AT_FDCWD, to.c_str(), RENAME_EXCHANGE) == 0) {
    fsync_dir(parent);
    return;  // `from` now holds the old map; TempDir removes it
  }
  // No atomic exchange here (EINVAL on some file systems): aside, in, remove.
  std::string aside = (parent / ("." + to.filename().string() + ".old-XXXXXX")).string();
  if (::mkdtemp(aside.data()) == nullptr || ::rmdir(aside.c_str()) != 0)
    throw make_error(to.string(), "cannot reserve a name to move the old map aside");
  if (std::rename(to.c_str(), aside.c_str()) != 0)
    throw make_error(to.string(),
                     std::string("cannot move the old map aside: ") + std::strerror(errno));
  if (std::rename(from.path().c_str(), to.c_str()) != 0) {
    const int err = errno;
    std::rename(aside.c_str(), to.c_str());  // put the old one back
    throw make_error(to.string(),
                     std::string("cannot rename the new map into place: ") + std::strerror(err));
  }
  from.reset(aside);  // removes the old map
  fsync_dir(parent);
}

bool is_map_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && fs::is_regular_file(p / kManifest, ec);
}

}  // namespace

DescriptorSpec spec_from_fields(const std::vector<std::pair<std::string, std::string>>& fields,
                                const std::string& where) {
  std::map<std::string, std::string> f(fields.begin(), fields.end());
  if (f.size() != fields.size()) throw make_error(where, "a field appears twice");
  auto take = [&](const char* key) {
    const auto it = f.find(key);
    if (it == f.end()) throw make_error(where, std::string("missing key '") + key + "'");
    std::string v = it->second;
    f.erase(it);
    return v;
  };
  auto number = [&](const char* key) {
    const std::string v = take(key);
    std::size_t n = 0;
    if (!parse_size(v, n)) throw make_error(where + "." + key, "'" + v + "' is not a whole number");
    return n;
  };
  DescriptorSpec s;
  const std::string kind = take("kind");
  if (kind == "binary")
    s.kind = DescriptorKind::Binary;
  else if (kind == "float")
    s.kind = DescriptorKind::Float;
  else
    throw make_error(where + ".kind", "'" + kind + "': expected binary or float");
  s.dims = number("dims");
  if (s.dims == 0) throw make_error(where + ".dims", "must be at least 1");
  s.method = take("method");
  const std::string channels = take("channels");
  for (std::size_t p = 0; p < channels.size();) {
    const std::size_t q = std::min(channels.find(' ', p), channels.size());
    if (q > p) s.channels.push_back(channels.substr(p, q - p));
    p = q + 1;
  }
  if (s.method == "ldb") {
    s.ldb_selection = take("ldb_selection");
    const std::string fp = take("ldb_fingerprint");
    char* end = nullptr;
    s.ldb_fingerprint = std::strtoull(fp.c_str(), &end, 16);
    if (fp.empty() || fp.size() > 16 || end != fp.c_str() + fp.size())
      throw make_error(where + ".ldb_fingerprint", "'" + fp + "' is not a hex number");
  }
  if (s.method == "thumbnail") {
    s.thumbnail.width = static_cast<int>(number("thumbnail_width"));
    s.thumbnail.height = static_cast<int>(number("thumbnail_height"));
    s.thumbnail.patch = static_cast<int>(number("thumbnail_patch"));
    const std::string un = take("thumbnail_unit_norm");
    if (un != "true" && un != "false")
      throw make_error(where + ".thumbnail_unit_norm", "'" + un + "': expected true or false");
    s.thumbnail.unit_norm = un == "true";
  }
  s.group = static_cast<int>(number("group"));
  if (!f.empty()) throw make_error(where, "unknown key '" + f.begin()->first + "'");
  return s;
}

namespace map_parse {


void parse_frames(CsvReader& csv, const manifest::ManifestSequence& ms, SequenceParts& parts) {
  std::vector<std::string_view> f;
  if (!csv.next(f) || f.size() != 5 || f[0] != "index" || f[1] != "timestamp" || f[2] != "source" ||
      f[3] != "x" || f[4] != "y")
    throw make_error(csv.path(), std::string("expected the header ") + kFramesHeader);
  parts.indices.reserve(ms.frames);
  parts.timestamps.reserve(ms.frames);
  parts.positions.reserve(ms.frames);
  std::vector<std::string_view> sources;
  if (ms.source == SourceKind::Images) sources.reserve(ms.frames);
  while (csv.next(f)) {
    if (parts.indices.size() == ms.frames)
      throw make_error(csv.where(), "more rows than the " + std::to_string(ms.frames) +
                                        " frames the manifest says");
    if (f.size() != 5)
      throw make_error(csv.where(), std::to_string(f.size()) + " fields, expected 5");
    std::size_t index = 0;
    if (!parse_size(f[0], index))
      throw make_error(csv.where(), "index '" + std::string(f[0]) + "' is not a whole number");
    parts.indices.push_back(index);
    double t = std::nan("");
    if (!f[1].empty() && !parse_double(f[1], t))
      throw make_error(csv.where(), "timestamp '" + std::string(f[1]) + "' is not a number");
    parts.timestamps.push_back(t);
    if (ms.source == SourceKind::Images) {
      if (f[2].empty()) throw make_error(csv.where(), "empty source path for an image frame");
      sources.push_back(f[2]);
    } else if (!f[2].empty()) {
      throw make_error(csv.where(), "a source path in a sequence of " + to_string(ms.source));
    }
    Position p;
    if (!f[3].empty() || !f[4].empty()) {
      if (!parse_double(f[3], p.x) || !parse_double(f[4], p.y))
        throw make_error(csv.where(), "position '" + std::string(f[3]) + "," + std::string(f[4]) +
                                          "' is not two numbers");
    }
    parts.positions.push_back(p);
  }
  if (parts.indices.size() != ms.frames)
    throw make_error(csv.path(), "has " + std::to_string(parts.indices.size()) +
                                " frames, the manifest says " + std::to_string(ms.frames));
  if (ms.source == SourceKind::Images) parts.sources = PathPool::build(sources);
}

std::vector<Correspondence> parse_correspondences(CsvReader& csv, const manifest::Manifest& m) {
  std::vector<std::string_view> f;
  if (!csv.next(f) || f.size() != 4 || f[0] != "sequence" || f[1] != "frame" ||
      f[2] != "other_sequence" || f[3] != "other_frame")
    throw make_error(csv.path(), std::string("expected the header ") + kCorrHeader);
  std::unordered_map<std::string_view, std::uint32_t> ids;
  for (std::size_t t = 0; t < m.sequences.size(); ++t)
    ids.emplace(m.sequences[t].name, static_cast<std::uint32_t>(t));
  std::vector<Correspondence> pairs;
  pairs.reserve(m.pairs);
  // Rows name the same few sequences over and over: the last two lookups are remembered.
  std::string_view last_name[2];
  std::uint32_t last_id[2] = {0, 0};
  while (csv.next(f)) {
    if (f.size() != 4)
      throw make_error(csv.where(), std::to_string(f.size()) + " fields, expected 4");
    FrameRef r[2];
    for (int k = 0; k < 2; ++k) {
      const std::string_view name = f[2 * k];
      std::uint32_t id;
      if (!last_name[k].empty() && name == last_name[k]) {
        id = last_id[k];
      } else {
        const auto it = ids.find(name);
        if (it == ids.end())
          throw make_error(csv.where(), "no sequence '" + std::string(name) + "' in the map");
        id = it->second;
        last_name[k] = it->first;
        last_id[k] = id;
      }
      std::size_t row = 0;
      if (!parse_size(f[2 * k + 1], row) || row >= m.sequences[id].frames)
        throw make_error(csv.where(), "frame '" + std::string(f[2 * k + 1]) +
                                          "' is not a frame of '" + std::string(name) + "'");
      r[k] = {id, static_cast<std::uint32_t>(row)};
    }
    if (r[0].sequence == r[1].sequence)
      throw make_error(csv.where(), "a correspondence within one sequence");
    pairs.push_back({r[0], r[1]});
  }
  if (pairs.size() != m.pairs)
    throw make_error(csv.path(), "has " + std::to_string(pairs.size()) + " pairs, the manifest says " +
                                std::to_string(m.pairs));
  return pairs;
}


}  // namespace map_parse


// --- public -------------------------------------------------------------------------------



std::vector<MapFile> map_files(const std::string& dir) {
  const Manifest m = read_manifest(dir);
  std::vector<MapFile> out;
  std::error_code ec;
  const auto msize = fs::file_size(fs::path(dir) / kManifest, ec);
  out.push_back({kManifest, ec ? 0 : static_cast<std::uint64_t>(msize), 0});
  for (const auto& s : m.sequences) {
    out.push_back({s.descriptors.name, s.descriptors.bytes, s.descriptors.crc32});
    out.push_back({s.frames_file.name, s.frames_file.bytes, s.frames_file.crc32});
  }
  out.push_back({m.correspondences.name, m.correspondences.bytes, m.correspondences.crc32});
  if (m.pq) out.push_back({m.pq_codebook.name, m.pq_codebook.bytes, m.pq_codebook.crc32});
  return out;
}

int map_format_version(const Map& map) {
  return map.pq() ? kMapFormatVersionPq : map.float16() ? kMapFormatVersionFloat16 : kMapFormatVersion;
}

namespace {
// Files kept in a map's folder beside the map's own (FAB-MAP models, `*.fabmap`, trained for
// this map) move to the new folder when the map is saved over itself: hard-linked (no copy,
// the old folder goes away), else copied.
void carry_attachments(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(from, ec)) {
    if (!e.is_regular_file(ec) || e.path().extension() != kAttachmentExtension) continue;
    const fs::path dest = to / e.path().filename();
    if (::link(e.path().c_str(), dest.c_str()) == 0) continue;
    std::error_code cec;
    if (!fs::copy_file(e.path(), dest, cec))
      throw make_error(e.path().string(), "cannot keep this file with the new map: " + cec.message());
  }
  if (ec) throw make_error(from.string(), "cannot list the map's folder: " + ec.message());
}
}  // namespace

void save_map(const Map& map, const std::string& dir, const SaveMapOptions& options) {
  fs::path target = fs::path(dir).lexically_normal();
  if (target.filename().empty()) target = target.parent_path();  // "maps/m/" -> "maps/m"
  if (target.empty() || target == "." || target == "..")
    throw make_error(dir, "not a usable map folder name");
  if (map.sequence_count() == 0) throw make_error(dir, "a map needs at least one sequence");
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw make_error(target.string(), "its folder " + parent.string() + " does not exist");
  bool exists = fs::exists(fs::symlink_status(target, ec));
  if (exists) {
    if (!is_map_dir(target)) {
      const bool empty_dir = fs::is_directory(target, ec) && fs::is_empty(target, ec);
      if (!empty_dir)
        throw make_error(target.string(), "exists and is not a seqloc map; refusing to replace it");
    } else if (!options.replace) {
      throw make_error(target.string(), "a map already exists here (replace it explicitly)");
    }
  }

  // One writer at a time: the caller's lock (taken before it loaded the map it changes) or
  // ours for the save. A new map's temporary folder holds a lock of its own, so that
  // another save does not take it for a leftover.
  MapWriteLock own_lock, tmp_lock;
  const MapWriteLock* lock = options.lock;
  const bool replacing = exists && is_map_dir(target);
  if (replacing) {
    if (!lock) {
      own_lock = MapWriteLock::acquire(target.string());
      lock = &own_lock;
    } else if (!lock->is((target / kMapLockFile).string())) {
      throw make_error(target.string(), "the writer lock given is not this map's");
    }
  } else {
    lock = nullptr;
  }
  remove_stale_temporaries(parent.string(), target.filename().string(), lock);
  TempDir tmp(parent, target.filename().string());
  if (lock) {
    if (::link(lock->path().c_str(), (tmp.path() / kMapLockFile).c_str()) != 0)
      throw make_error(target.string(), std::string("cannot link the lock file into the new "
                                                    "version: ") + std::strerror(errno));
  } else {
    tmp_lock = MapWriteLock::acquire_file((tmp.path() / kMapLockFile).string(), target.string());
  }
  std::vector<ManifestFile> desc_files, frame_files;
  for (const auto& s : map.sequences()) {
    const std::string dname = s.name() + ".descriptors.npy";
    const std::string fname = s.name() + ".frames.csv";
    const auto& st = s.storage();
    if (st && link_stored(st->descriptors, tmp.path() / dname)) {
      desc_files.push_back({dname, st->descriptors.bytes, st->descriptors.crc32});
    } else {
      const std::string p = (tmp.path() / dname).string();
      write_npy(p, s.descriptors());
      desc_files.push_back({dname, static_cast<std::uint64_t>(fs::file_size(p)), file_crc32(p)});
    }
    if (st && link_stored(st->frames, tmp.path() / fname))
      frame_files.push_back({fname, st->frames.bytes, st->frames.crc32});
    else
      frame_files.push_back(write_frames(s, tmp.path(), fname));
  }
  const ManifestFile corr = write_correspondences(map, tmp.path());
  ManifestFile pq_file;
  if (map.pq()) {
    const PqCodebook& cb = *map.pq();
    const std::string p = (tmp.path() / kPqCodebookFile).string();
    write_npy_matrix(p, cb.centroids().data(), cb.subquantizers() * PqCodebook::kCentroids,
                     cb.sub_dims());
    pq_file = {kPqCodebookFile, static_cast<std::uint64_t>(fs::file_size(p)), file_crc32(p)};
  }
  if (exists) carry_attachments(target, tmp.path());

  Manifest m;
  m.metadata = map.metadata();
  m.descriptor = map.descriptor_spec().fields();
  m.positions = map.position_frame();
  for (std::size_t t = 0; t < map.sequence_count(); ++t) {
    const Sequence& s = map.sequence(t);
    m.sequences.push_back({s.name(), s.condition(), s.source_kind(), s.video(), s.size(),
                           s.known_positions(), desc_files[t], frame_files[t], s.skipped()});
  }
  m.correspondences = corr;
  m.pairs = map.correspondence_count();
  m.float16 = map.float16();
  if (map.pq()) {
    m.pq = true;
    m.pq_subquantizers = map.pq()->subquantizers();
    m.pq_codebook = pq_file;
  }
  const std::string text = manifest_text(m, dir);
  {
    AtomicFileWriter w((tmp.path() / kManifest).string());
    w.write(text);
    w.commit();
  }
  fsync_dir(tmp.path());
  swap_into_place(tmp, target, exists);
}

namespace {

// Runs fn(0) .. fn(n - 1) on all cores (io/parallel.hpp). Every task runs; the error
// of the lowest failing index is rethrown, so messages do not depend on timing.
void run_tasks(std::size_t n, const std::function<void(std::size_t)>& fn) {
  parallel_for_index(n, fn);
}

Sequence load_sequence(const fs::path& root, const fs::path& shown, const ManifestSequence& ms,
                       const DescriptorSpec& spec, bool float16,
                       const std::shared_ptr<const PqCodebook>& pq, const LoadMapOptions& options) {
  SequenceParts parts;
  parts.name = ms.name;
  parts.condition = ms.condition;
  parts.source_kind = ms.source;
  parts.video = ms.video;
  parts.skipped = ms.skipped;
  const std::string dpath = (root / ms.descriptors.name).string();
  NpyReadOptions ro;
  ro.memory_map = options.memory_map;
  ro.keep_float16 = float16;
  if (spec.kind == DescriptorKind::Binary) ro.bits = spec.dims;
  if (pq) ro.bits = 8 * pq->subquantizers();  // uint8 [N, M] codes, read as bytes
  if (options.verify_checksums) {
    // Checked by the reader, in the pass that checks the values (one read of the file).
    ro.crc32 = ms.descriptors.crc32;
    ro.crc32_origin = "the manifest says";
  }
  try {
    parts.descriptors = read_npy_descriptors(dpath, ro);
  } catch (const Error&) {
    // A file refused before its checksum was reached (a damaged header, say) that also
    // differs from its checksum is reported as corrupt or changed, as the other files are.
    if (options.verify_checksums) {
      const std::uint32_t crc = file_crc32(dpath);
      if (crc != ms.descriptors.crc32)
        throw make_error(dpath, "checksum mismatch: CRC32 " + hex32(crc) + ", the manifest says " +
                                    hex32(ms.descriptors.crc32) +
                                    " (the file is corrupt or was changed)");
    }
    throw;
  }
  if (pq) {
    // Codes are uint8 [N, M] exactly: a wider row of bytes would read as codes with zero
    // padding, so the header is checked, not only the values.
    const NpyHeader h = read_npy_header(dpath);
    if (!parts.descriptors.is_binary() || h.descr != "|u1" || h.shape.size() != 2 ||
        h.shape[1] != pq->subquantizers())
      throw make_error(dpath, "holds " +
                                  (parts.descriptors.is_binary()
                                       ? h.descr + " rows of " +
                                             (h.shape.size() == 2 ? std::to_string(h.shape[1]) : "?") +
                                             " values"
                                       : parts.descriptors.storage_name() + " values") +
                                  ", the manifest says PQ codes (uint8, " +
                                  std::to_string(pq->subquantizers()) + " bytes a frame)");
    try {
      parts.descriptors = DescriptorMatrix::pq_from_bytes(std::move(parts.descriptors), pq);
    } catch (const Error& e) {
      throw make_error(dpath, e.what());
    }
  }
  if (parts.descriptors.is_float16() != float16)
    throw make_error(dpath, "holds " + parts.descriptors.storage_name() +
                                " descriptors, the manifest says " +
                                (float16 ? "float16" : "float32"));
  if (parts.descriptors.kind() != spec.kind || parts.descriptors.dims() != spec.dims)
    throw make_error(dpath, "holds " + to_string(parts.descriptors.kind()) + " descriptors of " +
                                std::to_string(parts.descriptors.dims()) + ", the manifest says " +
                                to_string(spec.kind) + " " + std::to_string(spec.dims));
  if (parts.descriptors.rows() != ms.frames)
    throw make_error(dpath, "has " + std::to_string(parts.descriptors.rows()) +
                                " rows, the manifest says " + std::to_string(ms.frames) +
                                " frames");

  const std::string fpath = (root / ms.frames_file.name).string();
  {
    CsvReader csv(fpath);
    map_parse::parse_frames(csv, ms, parts);
  }
  Sequence seq = [&] {
    try {
      return Sequence(std::move(parts));
    } catch (const Error& e) {
      throw make_error(fpath, e.what());
    }
  }();
  if (seq.known_positions() != ms.positions)
    throw make_error(fpath, "has " + std::to_string(seq.known_positions()) +
                                " known positions, the manifest says " +
                                std::to_string(ms.positions));
  seq.set_storage({{(shown / ms.descriptors.name).string(), ms.descriptors.bytes,
                    ms.descriptors.crc32},
                   {(shown / ms.frames_file.name).string(), ms.frames_file.bytes,
                    ms.frames_file.crc32}});
  return seq;
}

std::vector<Correspondence> load_correspondences(const fs::path& root, const Manifest& m) {
  CsvReader csv((root / m.correspondences.name).string());
  return map_parse::parse_correspondences(csv, m);
}

}  // namespace

// The map in `dir`, read through `io_dir` (the same folder, or a handle of it); storage
// paths name `dir`.
Map load_map_from(const std::string& io_dir, const std::string& dir, const LoadMapOptions& options) {
  const Manifest m = read_manifest(io_dir);
  const fs::path root(io_dir);
  const std::string mpath = (root / kManifest).string();
  const DescriptorSpec spec = spec_from_fields(m.descriptor, mpath + ": descriptor");
  if (options.expected_spec) {
    const std::string diff = spec.mismatch(*options.expected_spec);
    if (!diff.empty())
      throw make_error(dir, "the map's descriptor is not the one the config asks for: " + diff +
                                " (map vs config)");
  }

  // Sizes always, checksums unless told not to, before anything is parsed (the descriptor
  // files' checksums by their reader, in the pass that checks their values). Files are
  // independent, so they are checked - and then parsed - in parallel (a million-frame map
  // is ~180 MB to checksum and ~75 MB of CSV to parse, within one second on two cores).
  std::vector<const ManifestFile*> files, checked_here;
  for (const auto& s : m.sequences) {
    files.push_back(&s.descriptors);
    files.push_back(&s.frames_file);
    checked_here.push_back(&s.frames_file);  // descriptors: by their reader (load_sequence)
  }
  files.push_back(&m.correspondences);
  checked_here.push_back(&m.correspondences);
  if (m.pq) {
    files.push_back(&m.pq_codebook);
    checked_here.push_back(&m.pq_codebook);
  }
  for (const ManifestFile* f : files) {
    const fs::path p = root / f->name;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      throw make_error(p.string(), "missing (the manifest lists it)");
    const auto size = fs::file_size(p, ec);
    if (ec || size != f->bytes)
      throw make_error(p.string(), "is " + std::to_string(size) + " bytes, the manifest says " +
                                       std::to_string(f->bytes) + " (truncated or replaced)");
  }
  if (options.verify_checksums)
    run_tasks(checked_here.size(), [&](std::size_t i) {
      const std::string p = (root / checked_here[i]->name).string();
      const std::uint32_t crc = file_crc32(p);
      if (crc != checked_here[i]->crc32)
        throw make_error(p, "checksum mismatch: CRC32 " + hex32(crc) + ", the manifest says " +
                                hex32(checked_here[i]->crc32) + " (the file is corrupt or was changed)");
    });

  // The PQ codebook before the sequences: their codes are read as its codes.
  std::shared_ptr<const PqCodebook> pq;
  if (m.pq) {
    const std::string cpath = (root / m.pq_codebook.name).string();
    if (spec.kind != DescriptorKind::Float)
      throw make_error(mpath, "descriptor_storage pq, but the descriptors are " +
                                  to_string(spec.kind));
    const NpyHeader ch = read_npy_header(cpath);
    if (ch.descr != "<f4")
      throw make_error(cpath, "holds '" + ch.descr + "' values; a PQ codebook is float32 ('<f4')");
    const FloatMatrix c = read_npy_float_matrix(cpath);
    const std::size_t msub = m.pq_subquantizers;
    if (msub > spec.dims || spec.dims % msub != 0)
      throw make_error(mpath + ": pq_codebook.subquantizers",
                       std::to_string(msub) + " blocks do not divide the descriptor's float " +
                           std::to_string(spec.dims));
    if (c.rows != msub * PqCodebook::kCentroids || c.cols != spec.dims / msub)
      throw make_error(cpath, "is " + std::to_string(c.rows) + " x " + std::to_string(c.cols) +
                                  ", a codebook of " + std::to_string(msub) +
                                  " blocks of float " + std::to_string(spec.dims) + " is " +
                                  std::to_string(msub * PqCodebook::kCentroids) + " x " +
                                  std::to_string(spec.dims / msub));
    try {
      pq = std::make_shared<const PqCodebook>(spec.dims, msub, c.values);
    } catch (const Error& e) {
      throw make_error(cpath, e.what());
    }
  }
  std::vector<std::optional<Sequence>> sequences(m.sequences.size());
  std::vector<Correspondence> pairs;
  // The correspondences file is the largest: it goes first.
  run_tasks(m.sequences.size() + 1, [&](std::size_t i) {
    if (i == 0)
      pairs = load_correspondences(root, m);
    else
      sequences[i - 1] =
          load_sequence(root, fs::path(dir), m.sequences[i - 1], spec, m.float16, pq, options);
  });

  if (m.float16 && spec.kind != DescriptorKind::Float)
    throw make_error(mpath, "descriptor_storage float16, but the descriptors are " +
                                to_string(spec.kind));
  Map map(spec, m.positions);
  if (m.float16) map.set_float16(true);
  if (pq) map.set_pq(pq);
  map.metadata() = m.metadata;
  for (auto& s : sequences) map.add_sequence(std::move(*s));
  map.add_correspondences(pairs);
  if (map.correspondence_count() != m.pairs)
    throw make_error((root / m.correspondences.name).string(),
                     "has " + std::to_string(m.pairs) + " pairs but only " +
                         std::to_string(map.correspondence_count()) + " distinct ones");
  return map;
}

namespace {

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
    s.replace(p, from.size(), to);
}

bool same_inode(int fd, const std::string& path) {
  struct stat a {}, b {};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

}  // namespace

Map load_map(const std::string& dir, const LoadMapOptions& options) {
  // Every file is read through one handle of the folder (/proc/self/fd/N), so a save that
  // swaps a new version in meanwhile cannot mix two versions; when the folder read was
  // replaced (and its files removed) under the load, it starts again on the new folder.
  for (int attempt = 0;; ++attempt) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    const std::string handle = "/proc/self/fd/" + std::to_string(fd);
    std::error_code ec;
    if (fd < 0 || !fs::is_directory(handle, ec)) {
      if (fd >= 0) ::close(fd);
      return load_map_from(dir, dir, options);  // no handle: by name (errors as before)
    }
    try {
      Map map = load_map_from(handle, dir, options);
      ::close(fd);
      return map;
    } catch (const Error& e) {
      const bool replaced = !same_inode(fd, dir);
      ::close(fd);
      if (replaced && attempt < 50) continue;
      std::string what = e.what();
      replace_all(what, handle + "/", (fs::path(dir) / "").string());
      replace_all(what, handle, dir);
      throw Error(what);
    }
  }
}

}  // namespace seqloc
