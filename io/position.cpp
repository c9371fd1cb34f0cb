#include "io/position.hpp"

namespace seqloc {

std::string to_string(PositionKind kind) {
  switch (kind) {
    case PositionKind::None:
      return "none";
    case PositionKind::Metric:
      return "metric";
    case PositionKind::LatLon:
      return "latlon";
  }
  return "?";
}

}  // namespace seqloc
