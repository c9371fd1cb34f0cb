#pragma once
// Where a frame was taken: a position in a map's local frame, and what positions mean. The
// value types that a recording's frames carry (io/recorded_drive.hpp) and maps keep.
#include <cmath>
#include <cstdint>
#include <string>

namespace seqloc {

// Metres in the map's local frame (see PositionFrame). NaN x and y = unknown.
struct Position {
  double x = std::nan("");
  double y = std::nan("");
  bool known() const { return std::isfinite(x) && std::isfinite(y); }
};

// What positions mean in a map. Metric: x/y metres exactly as the inputs gave them (a CSV's
// x/y or UTM easting/northing from file names). LatLon: lat/lon degrees projected to
// east/north metres about the origin (maps/positions.hpp, LocalProjection). A map holds one kind;
// a drive of the other kind is refused, since the two frames cannot be related.
enum class PositionKind : std::uint8_t { None, Metric, LatLon };
std::string to_string(PositionKind kind);

}  // namespace seqloc
