#include "maps/build.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>

#include "io/error.hpp"
#include "io/frame_source.hpp"
#include "io/image_list.hpp"
#include "io/npy.hpp"
#include "maps/positions.hpp"
#include "maps/recorded_drive.hpp"
#include "seqloc/version.hpp"

namespace fs = std::filesystem;

namespace seqloc {

namespace {

bool has_extension(const std::string& path, std::initializer_list<const char*> exts) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* x : exts)
    if (e == x) return true;
  return false;
}

std::string absolute(const std::string& p) {
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  return (ec ? fs::path(p) : a).lexically_normal().string();
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// A drive's frames before they become a Sequence: one entry per map frame.
struct DriveFrames {
  SourceKind kind = SourceKind::Images;
  DescriptorMatrix descriptors;
  std::vector<std::size_t> indices;  // input number of each map frame
  std::vector<double> times;         // video only
  std::vector<std::string> paths;    // images only
  std::string video;
  std::size_t input_frames = 0;  // frames the source has (rows a pose file may name)
  std::vector<BadImage> skipped;
  // Recordings: positions the recording gave each map frame (position_kind None: none).
  PositionKind position_kind = PositionKind::None;
  std::vector<Position> positions;
  std::string positions_from;
};

// Per-input rows (`kept` = input number of each) -> map frames, grouped as configured.
void group_into(const Describer& describer, DescriptorMatrix rows,
                const std::vector<std::size_t>& kept, DriveFrames& out) {
  const auto n = static_cast<std::size_t>(describer.config().group);
  out.descriptors = n > 1 ? describer.group(rows) : std::move(rows);
  out.indices.clear();
  for (std::size_t g = 0; g * n < kept.size(); ++g) out.indices.push_back(kept[g * n]);
}

DescriptorMatrix read_precomputed(const std::string& path, const DescriptorSpec& spec,
                                  std::size_t expected_rows, const std::string& what) {
  NpyReadOptions ro;
  if (spec.kind == DescriptorKind::Binary) ro.bits = spec.dims;
  DescriptorMatrix m = read_npy_descriptors(path, ro);
  if (m.kind() != spec.kind || m.dims() != spec.dims)
    throw make_error(path, "holds " + to_string(m.kind()) + " descriptors of " +
                               std::to_string(m.dims()) + ", the map's descriptor is " +
                               spec.summary());
  if (expected_rows != 0 && m.rows() != expected_rows)
    throw make_error(path, "has " + std::to_string(m.rows()) + " rows, but the drive has " +
                               std::to_string(expected_rows) + " " + what);
  return m;
}

DriveFrames read_images(const Describer* describer, const DescriptorSpec& spec, const DriveInput& d,
                        const BuildOptions& options, std::vector<std::string> paths) {
  DriveFrames out;
  out.kind = SourceKind::Images;
  out.input_frames = paths.size();
  for (auto& p : paths) p = absolute(p);
  if (!d.descriptors.empty()) {
    const auto n = static_cast<std::size_t>(spec.group);
    const std::size_t groups = (paths.size() + n - 1) / n;
    out.descriptors =
        read_precomputed(d.descriptors, spec, groups,
                         n > 1 ? "groups of " + std::to_string(n) + " images" : "images");
    for (std::size_t g = 0; g < groups; ++g) out.indices.push_back(g * n);
  } else {
    DescribeOptions o;
    o.skip_unreadable = options.skip_unreadable;
    if (options.progress)
      o.progress = [&](std::size_t done, std::size_t total) {
        options.progress({d.name, done, total});
      };
    DescribedImages got = describe_images(*describer, paths, o);
    out.skipped = std::move(got.skipped);
    group_into(*describer, std::move(got.descriptors), got.kept, out);
  }
  for (std::size_t i : out.indices) out.paths.push_back(paths[i]);
  return out;
}

DriveFrames read_video(const Describer* describer, const DescriptorSpec& spec, const DriveInput& d,
                       const BuildOptions& options) {
  DriveFrames out;
  out.kind = SourceKind::Video;
  out.video = absolute(d.path);
  if (d.video_step < 1) throw make_error(d.path, "video step must be at least 1");
  std::error_code ec;
  if (fs::file_size(d.path, ec) == 0 || ec)
    throw make_error(d.path, "cannot open the video (empty file)");
  const std::unique_ptr<FrameSource> video = open_video_file(d.path, d.video_step);
  // Timestamps from the frame number and the container's frame rate: exact for constant
  // frame rates and independent of how a backend reports positions while seeking.
  const double fps = video->frame_rate();
  auto time_of = [&](std::size_t frame) {
    return fps > 0 ? static_cast<double>(frame) / fps : std::nan("");
  };
  const bool precomputed = !d.descriptors.empty();
  std::vector<std::size_t> kept;
  DescriptorMatrix all;
  if (precomputed) {
    // Only the frame numbers: the descriptors are the file's.
    while (true) {
      QueryFrame f;
      try {
        if (!video->next(f)) break;
      } catch (const FrameError&) {
      }
      kept.push_back(f.source_index);
    }
  } else {
    std::function<void(std::size_t, std::size_t)> progress;
    if (options.progress)
      progress = [&](std::size_t done, std::size_t total) {
        options.progress({d.name, done, total});
      };
    DescribedFrames got = describe_frames(*describer, *video, progress);
    for (auto& b : got.skipped) b.path = out.video + "#" + std::to_string(b.index);
    out.skipped = std::move(got.skipped);
    kept = std::move(got.kept);
    all = std::move(got.descriptors);
  }
  const std::size_t frames = video->input_frames();
  out.input_frames = frames;
  if (frames == 0) throw make_error(d.path, "the video has no frames (empty or unreadable)");
  if (precomputed) {
    const auto n = static_cast<std::size_t>(spec.group);
    const std::size_t groups = (kept.size() + n - 1) / n;
    out.descriptors = read_precomputed(d.descriptors, spec, groups, "video frames (after step)");
    for (std::size_t g = 0; g < groups; ++g) out.indices.push_back(kept[g * n]);
  } else {
    if (!out.skipped.empty() && !options.skip_unreadable) {
      std::string msg =
          std::to_string(out.skipped.size()) + " video frames could not be described:";
      for (std::size_t k = 0; k < out.skipped.size() && k < 20; ++k)
        msg += "\n  " + out.skipped[k].path + ": " + out.skipped[k].problem;
      throw make_error(d.path, msg);
    }
    if (kept.empty()) throw make_error(d.path, "no frame of the video could be described");
    group_into(*describer, std::move(all), kept, out);
  }
  for (std::size_t i : out.indices) out.times.push_back(time_of(i));
  return out;
}

DriveFrames read_recorded(const Describer* describer, const DriveInput& d,
                          const BuildOptions& options) {
  const RecordedDriveReader* reader = find_recorded_drive_reader(d.path);
  if (!reader) throw make_error(d.path, "no reader for this recording");
  if (!describer)
    throw make_error(d.path, "a map of external descriptors takes .npy drives, not recordings");
  if (!d.descriptors.empty())
    throw make_error(d.path,
                     "precomputed descriptors (--descriptors) are not taken for a recording");
  if (!d.poses.empty() && !d.poses_topic.empty())
    throw make_error(d.path, "give a pose file or a poses topic, not both");
  RecordedDriveOptions ro;
  ro.every = d.video_step;
  ro.min_distance_m = d.min_distance_m;
  ro.poses_topic = d.poses_topic;
  const std::unique_ptr<RecordedDrive> drive = reader->open(d.path, ro);
  std::function<void(std::size_t, std::size_t)> progress;
  if (options.progress)
    progress = [&](std::size_t done, std::size_t total) {
      options.progress({d.name, done, total});
    };
  DescribedRecording got = describe_recording(*describer, *drive, progress);
  if (!got.skipped.empty() && !options.skip_unreadable) {
    std::string msg =
        std::to_string(got.skipped.size()) + " frames could not be decoded or described:";
    for (std::size_t k = 0; k < got.skipped.size() && k < 20; ++k)
      msg += "\n  " + got.skipped[k].path + ": " + got.skipped[k].problem;
    throw make_error(d.path, msg);
  }
  if (got.frames.empty())
    throw make_error(drive->source(), "no frame of the recording could be described");
  DriveFrames out;
  out.kind = SourceKind::Video;
  out.video = drive->source();
  out.input_frames = got.input_frames;
  out.skipped = std::move(got.skipped);
  std::vector<std::size_t> kept;
  for (const auto& f : got.frames) kept.push_back(f.index);
  group_into(*describer, std::move(got.descriptors), kept, out);
  // A map frame of a group takes its first image's time and position.
  const auto n = static_cast<std::size_t>(describer->config().group);
  out.position_kind = drive->position_kind();
  out.positions_from = d.path + " (" + d.poses_topic + ")";
  for (std::size_t g = 0; g < out.indices.size(); ++g) {
    out.times.push_back(got.frames[g * n].timestamp);
    if (out.position_kind != PositionKind::None)
      out.positions.push_back(got.frames[g * n].position);
  }
  return out;
}

DriveFrames read_descriptor_drive(const DescriptorSpec& spec, const DriveInput& d) {
  DriveFrames out;
  out.kind = SourceKind::Descriptors;
  out.descriptors = read_precomputed(d.path, spec, 0, "");
  out.input_frames = out.descriptors.rows();
  out.indices.resize(out.descriptors.rows());
  for (std::size_t i = 0; i < out.indices.size(); ++i) out.indices[i] = i;
  return out;
}

// Positions (and pose-file timestamps) for the frames; `frame` is the map's position
// frame, set here by the first drive with positions.
void assign_positions(const DriveInput& d, const DriveFrames& f, PositionFrame& frame,
                      SequenceParts& parts) {
  FramePoses fp;
  std::string from;
  if (!d.poses.empty()) {
    fp = poses_for_frames(read_pose_table(d.poses), f.indices, f.times, f.input_frames);
    from = d.poses;
  } else if (f.position_kind != PositionKind::None) {
    fp.kind = f.position_kind;
    fp.values = f.positions;
    from = f.positions_from;
  } else if (f.kind == SourceKind::Images && !f.paths.empty() &&
             fs::path(f.paths[0]).filename().string().rfind('@', 0) == 0) {
    fp.kind = PositionKind::Metric;
    for (const auto& p : f.paths) {
      const auto pos = utm_from_file_name(p);
      if (!pos)
        throw make_error(p,
                         "the name does not start with @<utm_east>@<utm_north>@ like the "
                         "drive's other image names");
      fp.values.push_back(*pos);
    }
    from = "its image names (@utm_east@utm_north@...)";
  } else {
    return;
  }
  if (!fp.timestamps.empty()) {
    parts.timestamps = fp.timestamps;
    for (std::size_t i = 0; i < parts.timestamps.size() && i < f.times.size(); ++i)
      if (!std::isfinite(parts.timestamps[i])) parts.timestamps[i] = f.times[i];
  }
  const auto first =
      std::find_if(fp.values.begin(), fp.values.end(), [](const Position& p) { return p.known(); });
  if (first == fp.values.end()) return;  // a pose file without a single position
  const char* kind_text = fp.kind == PositionKind::LatLon ? "lat/lon" : "x/y metres";
  if (frame.kind == PositionKind::None) {
    frame.kind = fp.kind;
    if (fp.kind == PositionKind::LatLon) {
      frame.origin_lat = first->x;
      frame.origin_lon = first->y;
    }
  } else if (frame.kind != fp.kind) {
    throw Error(std::string("positions from ") + from + " are " + kind_text +
                ", but the map's positions are " +
                (frame.kind == PositionKind::LatLon ? "lat/lon" : "x/y metres") +
                ": a map holds one kind");
  }
  if (fp.kind == PositionKind::LatLon) {
    const LocalProjection proj(frame.origin_lat, frame.origin_lon);
    for (auto& p : fp.values)
      if (p.known()) p = proj.to_local(p.x, p.y);
  }
  for (const auto& p : fp.values)
    if (p.known() && (std::fabs(p.x) > 1e9 || std::fabs(p.y) > 1e9))
      throw Error("positions from " + from + " are more than 10^9 m from the map's origin");
  parts.positions = std::move(fp.values);
}

// `describer` is null for a map of external descriptors: every drive then brings its own.
Sequence read_drive(const Describer* describer, const DescriptorSpec& spec, const DriveInput& d,
                    const BuildOptions& options, PositionFrame& frame) {
  const std::string kind = drive_input_kind(d.path);
  DriveFrames f;
  if (kind == "descriptors") {
    if (!d.descriptors.empty())
      throw Error("the drive is a descriptor file; a second descriptor file has nothing to add");
    f = read_descriptor_drive(spec, d);
  } else if (kind == "video") {
    f = read_video(describer, spec, d, options);
  } else if (kind == "recorded") {
    f = read_recorded(describer, d, options);
  } else {
    std::vector<std::string> paths = resolve_images(d.path);
    if (paths.empty()) throw make_error(d.path, "no images");
    f = read_images(describer, spec, d, options, std::move(paths));
  }
  SequenceParts parts;
  parts.name = d.name;
  parts.condition = d.condition;
  parts.source_kind = f.kind;
  parts.video = f.video;
  parts.indices = f.indices;
  parts.timestamps = f.times;
  if (f.kind == SourceKind::Images) parts.sources = PathPool::build(f.paths);
  parts.skipped = std::move(f.skipped);
  assign_positions(d, f, frame, parts);
  parts.descriptors = std::move(f.descriptors);
  return Sequence(std::move(parts));
}

}  // namespace

std::string drive_input_kind(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return "images";
  if (find_recorded_drive_reader(path)) return "recorded";
  const std::string unclaimed = unclaimed_recording_problem(path);
  if (!unclaimed.empty()) throw make_error(path, unclaimed);
  if (!fs::exists(path, ec)) throw make_error(path, "no such folder or file");
  if (has_extension(path, {".npy"})) return "descriptors";
  if (is_video_file(path)) return "video";
  return "list";
}

DescriptorSpec external_descriptor_spec(DescriptorKind kind, std::size_t dims) {
  DescriptorSpec s;
  s.kind = kind;
  s.dims = dims;
  s.method = "external";
  s.group = 1;
  return s;
}

namespace {

void append(Map& map, const Describer* describer, const std::vector<DriveInput>& drives,
            const BuildOptions& options) {
  if (drives.empty()) throw Error("no drives given");
  const DescriptorSpec& spec = map.descriptor_spec();
  if (describer) {
    const std::string diff = describer->spec().mismatch(spec);
    if (!diff.empty())
      throw Error("the configured descriptor is not the map's: " + diff + " (config vs map)");
  } else if (spec.method != "external") {
    throw Error("the map's descriptor is " + spec.summary() +
                ", not external: its drives are described with the configured descriptor");
  }
  // Cheap checks for every drive before the expensive describing of any.
  std::size_t frames = map.frame_count();
  for (std::size_t i = 0; i < drives.size(); ++i) {
    const DriveInput& d = drives[i];
    const std::string where = "drive '" + d.name + "'";
    try {
      check_sequence_name(d.name);
      const std::string kind = drive_input_kind(d.path);
      std::error_code ec;
      if (!d.poses.empty() && !fs::is_regular_file(d.poses, ec))
        throw make_error(d.poses, "no such pose file");
      if (!d.descriptors.empty() && !fs::is_regular_file(d.descriptors, ec))
        throw make_error(d.descriptors, "no such descriptor file");
      if (kind != "recorded" && (!d.poses_topic.empty() || d.min_distance_m > 0))
        throw Error("--poses-topic and --min-distance are for recorded drives (a ROS bag)");
      if (!(d.min_distance_m >= 0) || !std::isfinite(d.min_distance_m))
        throw Error("--min-distance: expected a finite number of metres >= 0");
      if (!describer && kind != "descriptors" && d.descriptors.empty())
        throw Error("the map holds external descriptors: give the drive's descriptors (.npy)");
    } catch (const Error& e) {
      throw make_error(where, e.what());
    }
    if (map.find_sequence(d.name))
      throw make_error(where, "the map already has a sequence of that name");
    for (std::size_t k = 0; k < i; ++k)
      if (drives[k].name == d.name) throw make_error(where, "given twice");
  }
  if (map.sequence_count() + drives.size() > 65535)
    throw Error("a map holds at most 65535 sequences");

  PositionFrame frame = map.position_frame();
  std::vector<Sequence> sequences;
  for (const auto& d : drives) {
    try {
      sequences.push_back(read_drive(describer, spec, d, options, frame));
    } catch (const Error& e) {
      throw make_error("drive '" + d.name + "'", e.what());
    }
    frames += sequences.back().size();
    if (frames >= std::numeric_limits<FrameId>::max())
      throw Error("the map would exceed 2^32 - 2 frames");
  }

  // Commit: nothing below fails for a reason the checks above did not rule out.
  map.set_position_frame(frame);
  std::vector<std::size_t> added;
  for (auto& s : sequences) {
    added.push_back(map.sequence_count());
    map.add_sequence(std::move(s));
  }
  map.add_correspondences(correspondences_for(map, added, options.correspondences, options.radius_m,
                                              options.spatial_index));
  map.metadata()["modified"] = utc_now();
}

void stamp_created(Map& map) {
  map.metadata().erase("modified");
  map.metadata()["created"] = utc_now();
  map.metadata()["seqloc_version"] = SEQLOC_VERSION_STRING;
}

}  // namespace

void append_drives(Map& map, const Describer& describer, const std::vector<DriveInput>& drives,
                   const BuildOptions& options) {
  append(map, &describer, drives, options);
}

void append_external_drives(Map& map, const std::vector<DriveInput>& drives,
                            const BuildOptions& options) {
  append(map, nullptr, drives, options);
}

Map build_map(const Describer& describer, const std::vector<DriveInput>& drives,
              const BuildOptions& options) {
  Map map(describer.spec());
  append(map, &describer, drives, options);
  stamp_created(map);
  return map;
}

Map build_external_map(const std::vector<DriveInput>& drives, const BuildOptions& options) {
  if (drives.empty()) throw Error("no drives given");
  // The spec is the first descriptor file's kind and size; the others must agree.
  const DriveInput& d = drives[0];
  const std::string file = !d.descriptors.empty()
                               ? d.descriptors
                               : (drive_input_kind(d.path) == "descriptors" ? d.path : "");
  if (file.empty())
    throw make_error("drive '" + d.name + "'",
                     "external descriptors need the drive's descriptors (.npy)");
  DescriptorMatrix probe = read_npy_descriptors(file, [] {
    NpyReadOptions o;
    o.memory_map = true;
    return o;
  }());
  Map map(external_descriptor_spec(probe.kind(), probe.dims()));
  append(map, nullptr, drives, options);
  stamp_created(map);
  return map;
}

}  // namespace seqloc
