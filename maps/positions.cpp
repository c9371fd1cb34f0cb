#include "maps/positions.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <unordered_map>

#include "io/csv.hpp"
#include "io/error.hpp"

namespace seqloc {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kWgs84A = 6378137.0;          // semi-major axis, metres
constexpr double kWgs84E2 = 6.69437999014e-3;  // first eccentricity squared
constexpr double kDeg = kPi / 180.0;

int find_column(const std::vector<std::string>& header, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == n) return static_cast<int>(c);
  return -1;
}

std::string join_header(const std::vector<std::string>& h) {
  std::string s;
  for (const auto& c : h) s += (s.empty() ? "" : ",") + c;
  return s;
}

}  // namespace

LocalProjection::LocalProjection(double origin_lat, double origin_lon)
    : lat0_(origin_lat), lon0_(origin_lon) {
  if (!(std::fabs(origin_lat) <= 90.0) || !(std::fabs(origin_lon) <= 180.0))
    throw Error("projection origin " + std::to_string(origin_lat) + ", " +
                std::to_string(origin_lon) + " is not a latitude/longitude in degrees");
  const double s = std::sin(origin_lat * kDeg);
  const double w = std::sqrt(1.0 - kWgs84E2 * s * s);
  const double n = kWgs84A / w;                               // prime vertical
  const double m = kWgs84A * (1.0 - kWgs84E2) / (w * w * w);  // meridional
  metres_per_rad_east_ = n * std::cos(origin_lat * kDeg);
  metres_per_rad_north_ = m;
}

Position LocalProjection::to_local(double lat, double lon) const {
  double dlon = lon - lon0_;
  if (dlon > 180.0) dlon -= 360.0;
  if (dlon < -180.0) dlon += 360.0;
  return {metres_per_rad_east_ * dlon * kDeg, metres_per_rad_north_ * (lat - lat0_) * kDeg};
}

void LocalProjection::to_latlon(const Position& p, double& lat, double& lon) const {
  lat = lat0_ + p.y / metres_per_rad_north_ / kDeg;
  lon = metres_per_rad_east_ > 0 ? lon0_ + p.x / metres_per_rad_east_ / kDeg : lon0_;
  if (lon > 180.0) lon -= 360.0;
  if (lon < -180.0) lon += 360.0;
}

PoseTable read_pose_table(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw make_error(path, "no such pose file");
  CsvReader csv(path);
  std::vector<std::string_view> f;
  if (!csv.next(f)) throw make_error(path, "empty pose file: expected a header line");
  std::vector<std::string> header;
  for (auto v : f) header.push_back(lower(v));
  bool numeric_header = !header.empty();
  for (auto v : f) {
    double d;
    numeric_header = numeric_header && parse_double(v, d);
  }
  if (numeric_header)
    throw make_error(csv.where(),
                     "the first line must be a header naming the columns "
                     "(e.g. frame,x,y or timestamp,lat,lon)");

  PoseTable t;
  t.path = path;
  const int frame_col = find_column(header, {"frame", "frame_id", "frame_index", "frame_number",
                                             "frame_no", "index", "idx", "image_index"});
  const int time_col =
      find_column(header, {"timestamp", "time", "t", "stamp", "timestamp_s", "time_s", "seconds"});
  const int x_col = find_column(header, {"x", "x_m", "east", "easting", "utm_east", "utm_e"});
  const int y_col = find_column(header, {"y", "y_m", "north", "northing", "utm_north", "utm_n"});
  const int lat_col = find_column(header, {"lat", "latitude"});
  const int lon_col = find_column(header, {"lon", "lng", "long", "longitude"});
  if (frame_col < 0 && time_col < 0)
    throw make_error(path, "no frame or timestamp column (header: " + join_header(header) +
                               "; expected e.g. 'frame' or 'timestamp')");
  if ((x_col >= 0) != (y_col >= 0))
    throw make_error(path, std::string("has column '") + header[std::max(x_col, y_col)] +
                               "' but not its partner (x with y, east with north)");
  if ((lat_col >= 0) != (lon_col >= 0))
    throw make_error(path, std::string("has column '") + header[std::max(lat_col, lon_col)] +
                               "' but not its partner (lat with lon)");
  int a_col = x_col, b_col = y_col;
  t.kind = PositionKind::Metric;
  if (x_col < 0) {
    if (lat_col < 0)
      throw make_error(path, "no position columns (header: " + join_header(header) +
                                 "; expected x and y in metres, or lat and lon in degrees)");
    a_col = lat_col;
    b_col = lon_col;
    t.kind = PositionKind::LatLon;
  }
  t.has_frame = frame_col >= 0;
  t.has_timestamp = time_col >= 0;
  if (t.has_frame) t.columns = header[frame_col];
  if (t.has_timestamp) t.columns += (t.columns.empty() ? "" : ", ") + header[time_col];
  t.columns += ", " + header[a_col] + ", " + header[b_col];

  std::unordered_map<std::size_t, std::size_t> line_of_frame;
  while (csv.next(f)) {
    if (f.size() != header.size())
      throw make_error(csv.where(), std::to_string(f.size()) + " fields, but the header has " +
                                        std::to_string(header.size()));
    PoseRow r;
    r.line = csv.line();
    auto number = [&](int col, bool required, double& out) {
      if (f[col].empty()) {
        if (required) throw make_error(csv.where(), "column '" + header[col] + "' is empty");
        out = std::nan("");
        return;
      }
      if (!parse_double(f[col], out))
        throw make_error(csv.where(), "column '" + header[col] + "': '" + std::string(f[col]) +
                                          "' is not a number");
    };
    if (t.has_frame) {
      if (!parse_size(f[frame_col], r.frame))
        throw make_error(csv.where(), "column '" + header[frame_col] + "': '" +
                                          std::string(f[frame_col]) +
                                          "' is not a frame number (0, 1, 2, ...)");
      const auto [it, fresh] = line_of_frame.emplace(r.frame, r.line);
      if (!fresh)
        throw make_error(csv.where(), "frame " + std::to_string(r.frame) +
                                          " already appeared on line " +
                                          std::to_string(it->second));
    }
    if (t.has_timestamp) number(time_col, !t.has_frame, r.timestamp);
    number(a_col, false, r.value.x);
    number(b_col, false, r.value.y);
    if (std::isnan(r.value.x) != std::isnan(r.value.y))
      throw make_error(csv.where(),
                       "only one of '" + header[a_col] + "' and '" + header[b_col] + "' is given");
    if (t.kind == PositionKind::LatLon && r.value.known() &&
        (std::fabs(r.value.x) > 90.0 || std::fabs(r.value.y) > 180.0))
      throw make_error(csv.where(), "latitude " + std::string(f[a_col]) + ", longitude " +
                                        std::string(f[b_col]) + " is out of range");
    t.rows.push_back(r);
  }
  if (t.rows.empty()) throw make_error(path, "no rows after the header");
  return t;
}

std::optional<Position> utm_from_file_name(const std::string& path) {
  const std::string name = std::filesystem::path(path).filename().string();
  if (name.empty() || name[0] != '@') return std::nullopt;
  const std::size_t a = name.find('@', 1);
  if (a == std::string::npos) return std::nullopt;
  const std::size_t b = name.find('@', a + 1);
  if (b == std::string::npos) return std::nullopt;
  Position p;
  if (!parse_double(std::string_view(name).substr(1, a - 1), p.x) ||
      !parse_double(std::string_view(name).substr(a + 1, b - a - 1), p.y))
    return std::nullopt;
  return p;
}

FramePoses poses_for_frames(const PoseTable& table, const std::vector<std::size_t>& indices,
                            const std::vector<double>& frame_times, std::size_t input_frames) {
  FramePoses out;
  out.kind = table.kind;
  out.values.assign(indices.size(), Position{});
  if (table.has_frame) {
    std::unordered_map<std::size_t, const PoseRow*> by_frame;
    by_frame.reserve(table.rows.size());
    for (const auto& r : table.rows) {
      if (r.frame >= input_frames)
        throw make_error(table.path + ":" + std::to_string(r.line),
                         "frame " + std::to_string(r.frame) + ", but the drive has " +
                             std::to_string(input_frames) + " frames (0.." +
                             std::to_string(input_frames - 1) + ")");
      by_frame.emplace(r.frame, &r);
    }
    if (table.has_timestamp) out.timestamps.assign(indices.size(), std::nan(""));
    for (std::size_t i = 0; i < indices.size(); ++i) {
      const auto it = by_frame.find(indices[i]);
      if (it == by_frame.end()) continue;
      out.values[i] = it->second->value;
      if (table.has_timestamp) out.timestamps[i] = it->second->timestamp;
    }
    return out;
  }
  // Timestamp column only: interpolate at each frame's time.
  bool any_time = false;
  for (double t : frame_times) any_time = any_time || std::isfinite(t);
  if (frame_times.size() != indices.size() || !any_time)
    throw make_error(table.path,
                     "has no frame column, and the drive's frames have no "
                     "timestamps to match its timestamp column against (only "
                     "video frames have them): add a frame column");
  std::vector<const PoseRow*> rows;
  for (const auto& r : table.rows)
    if (r.value.known()) rows.push_back(&r);
  std::stable_sort(rows.begin(), rows.end(),
                   [](const PoseRow* a, const PoseRow* b) { return a->timestamp < b->timestamp; });
  for (std::size_t i = 0; i < indices.size(); ++i) {
    const double t = frame_times[i];
    if (!std::isfinite(t) || rows.empty()) continue;
    const auto it = std::lower_bound(rows.begin(), rows.end(), t,
                                     [](const PoseRow* r, double v) { return r->timestamp < v; });
    if (it == rows.end()) continue;
    if ((*it)->timestamp == t) {
      out.values[i] = (*it)->value;
      continue;
    }
    if (it == rows.begin()) continue;
    const PoseRow* hi = *it;
    const PoseRow* lo = *(it - 1);
    const double w = (t - lo->timestamp) / (hi->timestamp - lo->timestamp);
    double dy = hi->value.y - lo->value.y;
    if (table.kind == PositionKind::LatLon) {  // interpolate longitude across +-180
      if (dy > 180.0) dy -= 360.0;
      if (dy < -180.0) dy += 360.0;
    }
    out.values[i] = {lo->value.x + w * (hi->value.x - lo->value.x), lo->value.y + w * dy};
  }
  return out;
}

}  // namespace seqloc
