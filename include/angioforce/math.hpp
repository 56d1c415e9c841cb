#pragma once
/// Small math vocabulary shared by every module: 3-vectors and frames from Eigen.
/// All lengths in metres, angles in radians, forces in newtons.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace af {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kPi = 3.14159265358979323846;

/// True when every component of v is finite.
inline bool all_finite(const Vec3& v) noexcept {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

/// Any unit vector orthogonal to the unit vector t (deterministic choice).
inline Vec3 any_orthogonal(const Vec3& t) noexcept {
  const Vec3 a = std::abs(t.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return t.cross(a).normalized();
}

}  // namespace af
