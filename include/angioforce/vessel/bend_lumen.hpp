#pragma once
/// The `bend` phantom's lumen answered analytically: a straight inlet, a circular arc and a
/// straight outlet swept by one constant radius, with no polyline (docs/anatomy.md §3, bend).

#include "angioforce/vessel/lumen.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace af {

/// Exact lumen of `make_bend(p)`: the union of the inlet cylinder, the torus section of the arc
/// and the outlet cylinder (each clearance R - |p - c| with c the closest point of that piece's
/// axis; the largest wins, ties to the first piece). The arc's wall is smooth, where the
/// polyline's TubeLumen has a crease every bend_radius * max_arc_step. The inlet start and the
/// outlet end are open for `end_extension` [m] (as TubeLumenOptions::end_extension), then
/// capped by a hemisphere. `centerline()` is the polyline of make_bend(p) (for flow, branch
/// names, views and the MuJoCo reference, which builds its wall from it); `arc_length` is the
/// exact arc length. Hints are unused. Throws std::invalid_argument as make_bend does.
class BendLumen final : public Lumen {
 public:
  explicit BendLumen(const BendParams& p, double end_extension = 0.02);

  void query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                   std::span<std::int32_t> hints) const noexcept override;
  const CenterlineTree& centerline() const noexcept override;
  void bounds(Vec3& lo, Vec3& hi) const noexcept override;

  /// The access port of the phantom (the inlet's start, along +x).
  const AccessPort& access() const noexcept { return access_; }

 private:
  void query_one(const Vec3& p, LumenSample& s) const noexcept;

  CenterlineTree tree_;
  AccessPort access_;
  double l_in_ = 0.0;   // [m] inlet length
  double r_b_ = 0.0;    // [m] centerline radius of the arc
  double theta_ = 0.0;  // [rad] bend angle
  double l_out_ = 0.0;  // [m] outlet length
  double r_ = 0.0;      // [m] lumen radius
  double w_ = 0.0;      // [m] wall thickness
  double ext_ = 0.0;    // [m] open-end extension
  double flow_ = 0.0;   // [m^3/s] signed flow along the tangent
  Vec3 centre_;         // [m] centre of the arc
  Vec3 exit_;           // [m] end of the arc
  Vec3 t_out_;          // unit direction of the outlet
  Vec3 lo_, hi_;        // [m] bounds
};

}  // namespace af
