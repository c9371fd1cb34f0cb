#include "maps/correspondences.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <flann/flann.hpp>

#include "io/error.hpp"

namespace seqloc {

namespace {

// Candidate nearest: by squared distance, then by row (the tie rule).
struct Nearest {
  double d2 = std::numeric_limits<double>::infinity();
  std::uint32_t row = std::numeric_limits<std::uint32_t>::max();
  void offer(double dist2, std::uint32_t r) {
    if (dist2 < d2 || (dist2 == d2 && r < row)) {
      d2 = dist2;
      row = r;
    }
  }
  bool found() const { return row != std::numeric_limits<std::uint32_t>::max(); }
};

// The known positions of a sequence with their rows.
struct Points {
  std::vector<double> x, y;
  std::vector<std::uint32_t> row;
};

Points known_points(const Sequence& s) {
  Points p;
  if (!s.has_positions()) return p;
  p.x.reserve(s.known_positions());
  p.y.reserve(s.known_positions());
  p.row.reserve(s.known_positions());
  for (std::size_t r = 0; r < s.size(); ++r) {
    const Position q = s.position(r);
    if (!q.known()) continue;
    p.x.push_back(q.x);
    p.y.push_back(q.y);
    p.row.push_back(static_cast<std::uint32_t>(r));
  }
  return p;
}

class Grid {
 public:
  Grid(const Points& pts, double cell) : cell_(cell) {
    const std::size_t n = pts.row.size();
    std::vector<std::uint64_t> key(n);
    std::vector<std::uint32_t> order(n);
    for (std::size_t i = 0; i < n; ++i) {
      key[i] = cell_key(cell_of(pts.x[i]), cell_of(pts.y[i]));
      order[i] = static_cast<std::uint32_t>(i);
    }
    std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
      return key[a] != key[b] ? key[a] < key[b] : a < b;
    });
    keys_.resize(n);
    x_.resize(n);
    y_.resize(n);
    row_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      keys_[i] = key[order[i]];
      x_[i] = pts.x[order[i]];
      y_[i] = pts.y[order[i]];
      row_[i] = pts.row[order[i]];
    }
  }

  Nearest nearest(double x, double y, double radius) const {
    Nearest best;
    const double r2 = radius * radius;
    const std::int64_t cx = cell_of(x), cy = cell_of(y);
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      // Cells (cx + dx, cy - 1 .. cy + 1) are adjacent in key order.
      const std::uint64_t lo = cell_key(cx + dx, cy - 1), hi = cell_key(cx + dx, cy + 1);
      for (auto i = static_cast<std::size_t>(std::lower_bound(keys_.begin(), keys_.end(), lo) -
                                             keys_.begin());
           i < keys_.size() && keys_[i] <= hi; ++i) {
        const double ex = x_[i] - x, ey = y_[i] - y;
        const double d2 = ex * ex + ey * ey;
        if (d2 <= r2) best.offer(d2, row_[i]);
      }
    }
    return best;
  }

 private:
  // Cells are offset so that neighbours of any valid cell stay representable.
  static constexpr std::int64_t kBias = std::int64_t{1} << 31;
  std::int64_t cell_of(double v) const {
    const double c = std::floor(v / cell_);
    if (!(std::fabs(c) < static_cast<double>(kBias - 2)))
      throw Error("position " + std::to_string(v) +
                  " m is too far from the origin for the correspondence grid");
    return static_cast<std::int64_t>(c);
  }
  static std::uint64_t cell_key(std::int64_t cx, std::int64_t cy) {
    return (static_cast<std::uint64_t>(cx + kBias) << 32) | static_cast<std::uint64_t>(cy + kBias);
  }

  double cell_;
  std::vector<std::uint64_t> keys_;
  std::vector<double> x_, y_;
  std::vector<std::uint32_t> row_;
};

class KdTree {
 public:
  explicit KdTree(const Points& pts) : row_(pts.row) {
    xy_.resize(2 * pts.row.size());
    for (std::size_t i = 0; i < pts.row.size(); ++i) {
      xy_[2 * i] = pts.x[i];
      xy_[2 * i + 1] = pts.y[i];
    }
    if (!row_.empty()) {
      index_ = std::make_unique<Index>(flann::Matrix<double>(xy_.data(), row_.size(), 2),
                                       flann::KDTreeSingleIndexParams(16));
      index_->buildIndex();
    }
  }

  Nearest nearest(double x, double y, double radius) {
    Nearest best;
    if (!index_) return best;
    double q[2] = {x, y};
    // FLANN's radius is the squared distance, as a float, and it keeps only points
    // strictly inside: the smallest float above R^2 makes points exactly at R count (the
    // exact <= test below decides).
    float r2 = static_cast<float>(radius * radius);
    while (static_cast<double>(r2) <= radius * radius)
      r2 = std::nextafter(r2, std::numeric_limits<float>::infinity());
    flann::SearchParams params(flann::FLANN_CHECKS_UNLIMITED);
    params.sorted = false;
    index_->radiusSearch(flann::Matrix<double>(q, 1, 2), ids_, dists_, r2, params);
    const double exact_r2 = radius * radius;
    for (std::size_t k : ids_[0]) {
      const double ex = xy_[2 * k] - x, ey = xy_[2 * k + 1] - y;
      const double d2 = ex * ex + ey * ey;
      if (d2 <= exact_r2) best.offer(d2, row_[k]);
    }
    return best;
  }

 private:
  using Index = flann::KDTreeSingleIndex<flann::L2_Simple<double>>;
  std::vector<double> xy_;
  std::vector<std::uint32_t> row_;
  std::unique_ptr<Index> index_;
  std::vector<std::vector<std::size_t>> ids_;
  std::vector<std::vector<double>> dists_;
};

// For each point of `from`, its nearest in `index` within radius: (from row, to row).
template <typename Index>
void nearest_pairs(const Points& from, Index& index, double radius, bool from_is_a,
                   std::uint32_t ta, std::uint32_t tb, std::vector<Correspondence>& out) {
  for (std::size_t i = 0; i < from.row.size(); ++i) {
    const Nearest n = index.nearest(from.x[i], from.y[i], radius);
    if (!n.found()) continue;
    if (from_is_a)
      out.push_back({{ta, from.row[i]}, {tb, n.row}});
    else
      out.push_back({{ta, n.row}, {tb, from.row[i]}});
  }
}

}  // namespace

std::vector<Correspondence> correspondences_by_position(const Map& map, std::size_t a,
                                                        std::size_t b, double radius_m,
                                                        SpatialIndex index) {
  if (!(radius_m > 0) || !std::isfinite(radius_m))
    throw Error("correspondence radius must be a positive number of metres");
  if (a == b) throw Error("correspondences relate two different sequences");
  const Points pa = known_points(map.sequence(a));
  const Points pb = known_points(map.sequence(b));
  std::vector<Correspondence> out;
  if (pa.row.empty() || pb.row.empty()) return out;
  const auto ta = static_cast<std::uint32_t>(a), tb = static_cast<std::uint32_t>(b);
  out.reserve(pa.row.size() + pb.row.size());
  if (index == SpatialIndex::Grid) {
    Grid ga(pa, radius_m), gb(pb, radius_m);
    nearest_pairs(pa, gb, radius_m, true, ta, tb, out);
    nearest_pairs(pb, ga, radius_m, false, ta, tb, out);
  } else {
    KdTree ka(pa), kb(pb);
    nearest_pairs(pa, kb, radius_m, true, ta, tb, out);
    nearest_pairs(pb, ka, radius_m, false, ta, tb, out);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<Correspondence> correspondences_by_index(const Map& map, std::size_t a, std::size_t b) {
  if (a == b) throw Error("correspondences relate two different sequences");
  const Sequence& sa = map.sequence(a);
  const Sequence& sb = map.sequence(b);
  std::vector<Correspondence> out;
  for (std::size_t r = 0; r < sa.size(); ++r)
    if (const auto rb = sb.row_of_index(sa.index(r)))
      out.push_back({{static_cast<std::uint32_t>(a), static_cast<std::uint32_t>(r)},
                     {static_cast<std::uint32_t>(b), static_cast<std::uint32_t>(*rb)}});
  return out;
}

std::string to_string(CorrespondenceRule rule) {
  switch (rule) {
    case CorrespondenceRule::Positions:
      return "positions";
    case CorrespondenceRule::FrameIndex:
      return "index";
    case CorrespondenceRule::None:
      return "none";
  }
  return "?";
}

CorrespondenceRule parse_correspondence_rule(const std::string& text) {
  if (text == "positions") return CorrespondenceRule::Positions;
  if (text == "index") return CorrespondenceRule::FrameIndex;
  if (text == "none") return CorrespondenceRule::None;
  throw Error("correspondences '" + text + "': expected positions, index or none");
}

std::vector<Correspondence> correspondences_for(const Map& map,
                                                const std::vector<std::size_t>& sequences,
                                                CorrespondenceRule rule, double radius_m,
                                                SpatialIndex index) {
  std::vector<Correspondence> out;
  if (rule == CorrespondenceRule::None) return out;
  std::vector<bool> is_new(map.sequence_count(), false);
  for (std::size_t t : sequences) is_new.at(t) = true;
  for (std::size_t a = 0; a < map.sequence_count(); ++a)
    for (std::size_t b = a + 1; b < map.sequence_count(); ++b) {
      if (!is_new[a] && !is_new[b]) continue;
      auto pairs = rule == CorrespondenceRule::Positions
                       ? correspondences_by_position(map, a, b, radius_m, index)
                       : correspondences_by_index(map, a, b);
      out.insert(out.end(), pairs.begin(), pairs.end());
    }
  return out;
}

}  // namespace seqloc
