#pragma once
/// Centerline tree of a vessel lumen: the paper's "countless short round tubes" (Fig. 5).
/// Each branch is a polyline with the lumen radius and wall thickness per point, and one
/// volumetric flow rate. Procedural phantoms and CT-derived anatomy both produce this.

#include <string>
#include <vector>

#include "angioforce/math.hpp"

namespace af {

/// One branch of the centerline tree. Points run from the branch's start (the end nearer the
/// tree's root / access) to its end.
struct Branch {
  std::string name;                   ///< e.g. "descending-aorta", "left-iliac"
  std::vector<Vec3> points;           ///< [m] centerline polyline, >= 2 points
  std::vector<double> radius;         ///< [m] lumen radius R at each point (> 0)
  std::vector<double> wall_thickness; ///< [m] wall thickness X at each point (> 0)
  double flow_rate = 0.0;             ///< [m^3/s] volumetric flow Q, >= 0
  /// +1: blood flows from points.front() to points.back(); -1: the other way.
  int flow_direction = +1;
  int parent_index = -1;              ///< branch this one leaves from, -1 for a root
  double parent_arc_length = 0.0;     ///< [m] arc length on the parent where it leaves
};

/// The whole tree. Branch 0 is the root (where the instrument usually enters).
struct CenterlineTree {
  std::vector<Branch> branches;
};

/// Arc length of a branch polyline [m].
double branch_length(const Branch& b);

/// Throws std::invalid_argument naming the branch and the field when the tree is malformed
/// (fewer than 2 points, size mismatch, non-finite, non-positive radius or thickness,
/// negative flow, zero-length segment, bad parent index).
void validate(const CenterlineTree& tree);

}  // namespace af
