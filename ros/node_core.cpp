#include "ros/node_core.hpp"

#include <limits>

namespace seqloc::ros1 {

seqloc_msgs::Match match_message(const LocalizeResult& r, const Map& map, std::uint64_t query,
                                 std::uint32_t stream, double localize_seconds) {
  seqloc_msgs::Match m;
  m.query = query;
  m.stream = stream;
  m.state = r.matched ? "real" : "hidden";
  m.frame = -1;
  if (r.matched) {
    m.sequence = map.sequence(r.match.sequence).name();
    m.frame = static_cast<std::int64_t>(r.match.frame);
    const Position p = map.sequence(r.match.sequence).position(r.match.frame);
    m.has_position = p.known();
    if (p.known()) {
      m.position.x = p.x;
      m.position.y = p.y;
    }
  }
  m.cost = r.cost;
  m.confidence = r.confidence;
  m.lost = r.lost;
  m.relocalized = r.relocalized;
  m.evaluations = static_cast<std::uint32_t>(r.evaluations);
  m.localize_seconds = localize_seconds;
  return m;
}

seqloc_msgs::Match failed_match_message(std::uint64_t query, std::uint32_t stream) {
  seqloc_msgs::Match m;
  m.query = query;
  m.stream = stream;
  m.state = "hidden";
  m.frame = -1;
  m.cost = std::numeric_limits<double>::quiet_NaN();
  m.confidence = std::numeric_limits<double>::quiet_NaN();
  m.localize_seconds = std::numeric_limits<double>::quiet_NaN();
  return m;
}

}  // namespace seqloc::ros1
