#pragma once
// In-reference correspondences M(j, t) from what is known of the frames: positions
// (frames of two sequences within R metres) or frame numbers (datasets whose sequences
// are aligned by construction, e.g. Nordland's summer/winter frame k).
//
// The rule for positions: for every frame of sequence A with a position, the nearest frame
// of sequence B if it lies within R - and the same from B to A; the pair set is the union,
// so M is symmetric. Nearest-only (not every frame within R) keeps M small and its entries
// meaningful: at 1.5 m frame spacing and R = 25 m, "all within R" would give ~33 partners
// per frame and sequence, most of them not the same view. Ties in distance go to the lower
// row, so the result does not depend on the index used.
//
// Spatial index. Both are exact and give identical pairs (tests compare them with a plain
// O(n m) scan):
//  - Grid: a uniform grid of R-sized cells, points sorted by cell; a query scans the 3x3
//    cells around it (three binary searches, then contiguous memory).
//  - KdTree: FLANN's exact single kd-tree (KDTreeSingleIndex), radius search, then the
//    nearest by the same tie rule.
// Measured by `seqloc bench map` (4 drives of one route, every pair of drives both ways,
// this 2-core machine): 10k frames 0.012 s grid / 0.019 s kd-tree, 100k 0.12 / 0.20 s,
// 1M 1.36 / 2.31 s, identical pairs each time. The grid is the default: ~1.7x faster, no
// allocation per query (FLANN's radius search fills vectors) and no parameter to tune; a
// kd-tree would win only for very uneven densities (thousands of frames in one R-sized
// cell), which a sampled drive does not produce.
#include <cstddef>
#include <vector>

#include "maps/map.hpp"

namespace seqloc {

enum class SpatialIndex { Grid, KdTree };

// Pairs between sequences a and b by position (see above). Frames without a position take
// part in nothing. radius_m must be > 0 and finite.
std::vector<Correspondence> correspondences_by_position(const Map& map, std::size_t a,
                                                        std::size_t b, double radius_m,
                                                        SpatialIndex index = SpatialIndex::Grid);

// Pairs of frames with the same source number (Sequence::index) in sequences a and b.
std::vector<Correspondence> correspondences_by_index(const Map& map, std::size_t a, std::size_t b);

// How a build relates a new drive to the map's other sequences.
enum class CorrespondenceRule { Positions, FrameIndex, None };
std::string to_string(CorrespondenceRule rule);
CorrespondenceRule parse_correspondence_rule(const std::string& text);

// Pairs between each of `sequences` and every other sequence of the map (each pair of
// sequences once).
std::vector<Correspondence> correspondences_for(const Map& map,
                                                const std::vector<std::size_t>& sequences,
                                                CorrespondenceRule rule, double radius_m,
                                                SpatialIndex index = SpatialIndex::Grid);

}  // namespace seqloc
