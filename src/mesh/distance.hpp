#pragma once
// Exact signed distance to a closed triangle mesh: a bounding volume hierarchy for the nearest
// triangle and angle-weighted pseudo-normals for the sign (Baerentzen & Aanaes, IEEE TVCG 11(3),
// 2005). Used to fill the signed distance field once; not on the haptic path.
#include <array>
#include <vector>

#include "angioforce/mesh/surface.hpp"

namespace af::mesh_detail {

/// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
/// `feature`: 0 face interior, 1..3 edge ab, bc, ca, 4..6 vertex a, b, c.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                         int& feature) noexcept;

class SignedDistance {
 public:
  /// `mesh` must be closed, consistently wound with normals INTO the inside.
  explicit SignedDistance(const TriangleMesh& mesh);

  struct Result {
    double distance = 0.0;  ///< signed: > 0 inside (the side the normals point to)
    Vec3 closest = Vec3::Zero();
    int triangle = -1;
  };
  /// `hint_triangle` (or -1) seeds the search bound with that triangle's distance.
  Result query(const Vec3& p, int hint_triangle = -1) const;
  /// The same, but only triangles nearer than `max_distance` [m] are searched: when there is
  /// none, the result has triangle -1 (and distance 0), and |d(p)| >= max_distance. A small
  /// bound prunes the search early far from the surface.
  Result query_within(const Vec3& p, int hint_triangle, double max_distance) const;
  /// Unsigned distance only; `triangle` = -1 (distance max_distance) when none is nearer.
  double unsigned_distance(const Vec3& p, int hint_triangle, int& triangle,
                           double max_distance = 1e150) const;

  /// The leaves of the hierarchy, flattened (structure of arrays, boxes in double) for many
  /// searches from points of one small box: see gather_leaves and query_local.
  struct LocalLeaves {
    std::vector<double> lo[3], hi[3];  ///< [m] leaf boxes
    std::vector<int> first, count;     ///< leaf triangles: order_[first .. first + count)
    std::vector<double> gap;           ///< [m] box distance from `centre`, ascending
    Vec3 centre = Vec3::Zero();        ///< [m] of the box they were gathered for
  };
  /// Collects the leaves whose boxes come nearer than `reach` [m] to the box [lo, hi].
  void gather_leaves(const Vec3& lo, const Vec3& hi, double reach, LocalLeaves& out) const;
  /// The same from the leaves `from` (gathered for a box that holds [lo, hi]), not the tree.
  static void gather_leaves(const LocalLeaves& from, const Vec3& lo, const Vec3& hi, double reach,
                            LocalLeaves& out);
  /// query_within(p, hint_triangle, max_distance) for p inside the box given to gather_leaves
  /// and max_distance <= its reach, from the gathered leaves only: every triangle nearer than
  /// max_distance to p lies in one of them, so the distance is the same.
  Result query_local(const Vec3& p, int hint_triangle, double max_distance,
                     const LocalLeaves& leaves) const;

  std::size_t memory_bytes() const;

 private:
  struct Node {
    Eigen::Vector3f lo, hi;
    int left = -1;  // child index, or -1 for a leaf
    int right = -1;
    int first = 0;  // leaf: first index into order_
    int count = 0;
  };
  int build(int first, int count, int depth);
  Result signed_result(const Vec3& p, int triangle, double distance) const;
  double box_dist2(const Node& n, const Vec3& p) const noexcept;

  std::vector<Vec3> v_;
  std::vector<std::array<int, 3>> t_;
  std::vector<Vec3> face_n_;                 // unit face normals (zero for zero area)
  std::vector<std::array<Vec3, 3>> edge_n_;  // pseudo-normal per triangle edge (ab, bc, ca)
  std::vector<Vec3> vert_n_;                 // angle-weighted vertex pseudo-normals
  std::vector<Node> nodes_;
  std::vector<int> order_;
  std::vector<Vec3> centroid_;
};

}  // namespace af::mesh_detail
