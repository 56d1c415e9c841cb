#pragma once
/// The one query interface behind which every vessel stands: procedural tubes built from a
/// centerline tree (TubeLumen) and CT surfaces (MeshLumen, issue 3). The haptic path calls
/// `query_batch` once per step for all rod nodes: one virtual call per step, none per node.

#include <cstdint>
#include <span>
#include <vector>

#include "angioforce/math.hpp"
#include "angioforce/vessel/centerline.hpp"

namespace af {

/// What the lumen knows about one point.
struct LumenSample {
  /// [m] signed distance from the point to the wall: > 0 inside the lumen, < 0 outside.
  double clearance = 0.0;
  /// unit normal of the wall at the nearest wall point, pointing INTO the lumen (the direction
  /// in which the wall pushes an instrument that presses on it).
  Vec3 n_wall = Vec3::UnitX();
  /// nearest centerline place
  int branch_index = 0;
  double arc_length = 0.0;       ///< [m] along that branch from its first point
  Vec3 tangent = Vec3::UnitX();  ///< unit centerline tangent, in the branch's point order
  double radius = 0.0;           ///< [m] local lumen radius R
  double wall_thickness = 0.0;   ///< [m] local wall thickness X
  /// [m^3/s] signed flow along `tangent` (flow_rate * flow_direction of the branch)
  double flow_along_tangent = 0.0;
  // another instrument's lumen wall (coaxial sets, docs/physics.md §8); a vessel leaves these
  /// [N/m^2] > 0: the wall is a device's, with this contact stiffness per unit rod length in
  /// place of the paper's vessel-wall law (eq. 1-2); 0: a vessel wall
  double contact_stiffness = 0.0;
  /// [-] friction coefficient at this wall; < 0: the model's forces.friction.mu
  double contact_mu = -1.0;
  /// [m/s] velocity of the wall (friction and contact damping act on the velocity relative to it)
  Vec3 wall_velocity = Vec3::Zero();
};

/// Abstract lumen. Implementations are immutable after construction and safe to query from
/// several threads at once (hints are per caller).
class Lumen {
 public:
  virtual ~Lumen() = default;

  /// Queries every point. `hints[i]` is an opaque per-point cache (e.g. last segment index) the
  /// caller keeps between steps for temporal coherence; start with -1. Sizes of all spans must
  /// match. noexcept, allocation-free, bounded time per point.
  virtual void query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                           std::span<std::int32_t> hints) const noexcept = 0;

  /// The centerline tree that this lumen follows (for flow, branch names, views).
  virtual const CenterlineTree& centerline() const noexcept = 0;

  /// Axis-aligned bounding box of the lumen [m].
  virtual void bounds(Vec3& lo, Vec3& hi) const noexcept = 0;

  /// The wall surface for display [m]: xyz triples and triangle vertex indices. The default has
  /// none (views then draw tubes from the centerline); CT lumens give their surface. Not for the
  /// haptic path.
  virtual void display_surface(std::vector<float>& xyz,
                               std::vector<std::uint32_t>& triangles) const {
    xyz.clear();
    triangles.clear();
  }

  /// Convenience single-point query (not for the haptic path).
  LumenSample query(const Vec3& p) const noexcept {
    LumenSample s;
    std::int32_t hint = -1;
    query_batch(std::span<const Vec3>(&p, 1), std::span<LumenSample>(&s, 1),
                std::span<std::int32_t>(&hint, 1));
    return s;
  }
};

/// Where and in which direction the instrument enters the vessel: the sheath lies along
/// -direction behind `point`.
struct AccessPort {
  Vec3 point = Vec3::Zero();       ///< [m]
  Vec3 direction = Vec3::UnitX();  ///< unit, into the vessel
};

}  // namespace af
