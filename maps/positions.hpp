#pragma once
// Where frames were taken: pose CSV files, UTM coordinates in file names, and lat/lon
// projected to local metres.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "maps/map.hpp"

namespace seqloc {

// Lat/lon (degrees, WGS84) <-> east/north metres about an origin, by the local tangent
// plane of the ellipsoid: east = N(lat0) cos(lat0) dlon, north = M(lat0) dlat, with the
// prime-vertical and meridional radii of curvature N and M at the origin (an
// equirectangular projection with the ellipsoid's local scale, not the sphere's, which is
// off by up to 0.7 %). Its error grows with the distance from the origin: scale along
// east-west changes by about tan(lat0) * dlat, i.e. 0.16 % per 10 km north-south at 45
// degrees (0.27 % at 60). Correspondences compare frames that are metres apart, so what
// matters is that local scale: within 10 km of the origin, a 25 m radius is off by less
// than 7 cm below 60 degrees latitude. City scale is fine; a map spanning hundreds of
// kilometres should use projected x/y (e.g. UTM) instead.
class LocalProjection {
 public:
  LocalProjection(double origin_lat, double origin_lon);
  Position to_local(double lat, double lon) const;
  void to_latlon(const Position& p, double& lat, double& lon) const;

 private:
  double lat0_, lon0_;
  double metres_per_rad_east_, metres_per_rad_north_;
};

// A pose file: a header naming the columns, then one row per frame. Column names are
// matched case-insensitively:
//   frame      frame, frame_id, frame_index, frame_number, frame_no, index, idx, image_index
//   timestamp  timestamp, time, t, stamp, timestamp_s, time_s, seconds
//   x / y      x, x_m, east, easting, utm_east, utm_e / y, y_m, north, northing, utm_north,
//              utm_n (metres)
//   lat / lon  lat, latitude / lon, lng, long, longitude (degrees)
// It needs a frame or a timestamp column, and x/y or lat/lon (x/y wins when both are
// there: metres need no projection). An empty position cell means "unknown here"; any
// other cell that is not a number is an error naming the file, line and column.
struct PoseRow {
  std::size_t line = 0;
  std::size_t frame = 0;            // has_frame only
  double timestamp = std::nan("");  // NaN when absent or empty
  Position value;                   // x/y metres, or (x = lat, y = lon) degrees
};

struct PoseTable {
  std::string path;
  PositionKind kind = PositionKind::Metric;  // Metric or LatLon
  bool has_frame = false;
  bool has_timestamp = false;
  std::vector<PoseRow> rows;
  std::string columns;  // "frame, x, y" - what was used, for messages
};

PoseTable read_pose_table(const std::string& path);

// UTM easting and northing from a file name in the VPR-methods-evaluation convention,
// "@<utm_east>@<utm_north>@<zone>@<letter>@<lat>@<lon>@...". nullopt when the name does
// not start with '@' or its first two fields are not numbers.
std::optional<Position> utm_from_file_name(const std::string& path);

// The poses of a drive's frames. `indices` are the frames' source numbers (input position
// or video frame number), `frame_times` their timestamps when the source knows them (video;
// else empty), `input_frames` how many frames the source has (a row beyond it is an error).
//  - With a frame column, a frame takes the row of its number (rows of skipped frames are
//    ignored) and, when there is one, that row's timestamp.
//  - With only a timestamp column, positions are interpolated linearly at each frame's
//    time between the two rows around it; frames outside the rows' time span get none.
//    This needs frame times (a video); for images it is an error.
struct FramePoses {
  PositionKind kind = PositionKind::Metric;
  std::vector<Position> values;    // one per frame; !known() = no position
  std::vector<double> timestamps;  // from the table (frame column + timestamp column), else empty
};
FramePoses poses_for_frames(const PoseTable& table, const std::vector<std::size_t>& indices,
                            const std::vector<double>& frame_times, std::size_t input_frames);

}  // namespace seqloc
