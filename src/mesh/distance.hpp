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
  /// Unsigned distance only.
  double unsigned_distance(const Vec3& p, int hint_triangle, int& triangle) const;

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
