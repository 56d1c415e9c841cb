#pragma once
/// Procedural lumen: a centerline tree swept as circular tubes, and the built-in phantoms.

#include <memory>
#include <string>
#include <vector>

#include "angioforce/vessel/lumen.hpp"

namespace af {

/// Construction options of a TubeLumen (all have defaults; lengths in metres).
struct TubeLumenOptions {
  /// [m] open ends: the tube of a terminal branch end (no child within one lumen radius of the
  /// end) and the start of every root branch (the access inlet) continue straight, with the end
  /// radius, for this length, so that an instrument can leave through an outlet; 0 closes them
  /// with a hemispherical cap.
  double end_extension = 0.02;
  /// [m] the spatial index answers exactly (the same as an exhaustive search over all segments)
  /// wherever the best clearance is > -query_margin; farther out the answer is still defined
  /// (a nearby segment, clearance negative) but not necessarily the exhaustive maximum.
  double query_margin = 0.005;
  /// [m] grid cell edge; 0 picks one from the radii (about a quarter of the largest radius).
  double cell_size = 0.0;
};

/// Lumen made of the tree's segments swept as tubes whose radius varies linearly along each
/// segment (truncated cones); branches overlap at bifurcations and the lumen is their union
/// (a point's clearance is the largest over the segments near it). Nearest-segment search uses
/// a uniform grid built once at construction; a query touches a bounded number of cells.
/// Per segment, clearance = R(u) - |p - c(u)| with c the closest axis point (docs/anatomy.md).
/// In the straight extensions of open ends (TubeLumenOptions::end_extension) `arc_length` is
/// < 0 before a root's first point and > the branch length past a terminal end. Hints are
/// segment indices; any hint value gives the same (bit-identical) answer.
class TubeLumen final : public Lumen {
 public:
  /// Validates the tree (throws std::invalid_argument naming the problem) and builds the index.
  explicit TubeLumen(CenterlineTree tree, const TubeLumenOptions& options = {});
  ~TubeLumen() override;
  TubeLumen(const TubeLumen&) = delete;
  TubeLumen& operator=(const TubeLumen&) = delete;

  void query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                   std::span<std::int32_t> hints) const noexcept override;
  const CenterlineTree& centerline() const noexcept override;
  void bounds(Vec3& lo, Vec3& hi) const noexcept override;

  /// The same answer computed by scanning every segment (no index, O(n_segments)); for tests
  /// and tools, not for the haptic path.
  LumenSample query_exhaustive(const Vec3& p) const noexcept;

  /// Number of tube segments (hint values are segment indices in [0, n_segments())).
  int n_segments() const noexcept;
  /// Largest number of segments listed in one grid cell (the bound on work per query).
  int max_cell_candidates() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A procedural phantom: its centerline tree, the access port, and a one-line description.
struct Phantom {
  CenterlineTree tree;
  AccessPort access;
  std::string description;
};

/// `straight`: one straight tube along +x starting at the origin; access at the origin.
struct StraightParams {
  double length = 0.20;            ///< [m]
  double radius = 4.0e-3;          ///< [m] lumen radius
  double wall_thickness = 0.4e-3;  ///< [m] (paper §III.A)
  double flow_rate = 0.0;          ///< [m^3/s]
};
Phantom make_straight(const StraightParams& p);

/// `stenosis`: a straight tube whose radius narrows smoothly (cosine profile) to
/// (1 - severity) of the nominal radius at `center` over `stenosis_length`.
struct StenosisParams {
  double length = 0.20;            ///< [m]
  double radius = 4.0e-3;          ///< [m] nominal lumen radius
  double wall_thickness = 0.4e-3;  ///< [m]
  double severity = 0.5;           ///< [-] diameter reduction at the throat, 0..0.95
  double center = 0.10;            ///< [m] throat position along the tube
  double stenosis_length = 0.02;   ///< [m] length of the narrowed region
  double flow_rate = 0.0;          ///< [m^3/s]
};
Phantom make_stenosis(const StenosisParams& p);

/// `bend`: the paper's validation model (Fig. 8): a straight inlet along +x, one circular bend
/// of `bend_angle` with centerline radius `bend_radius` in the x-y plane, a straight outlet.
struct BendParams {
  double inlet_length = 0.03;      ///< [m]
  double bend_radius = 0.03;       ///< [m] radius of curvature of the centerline in the bend
  double bend_angle = 0.5236;      ///< [rad]
  double outlet_length = 0.06;     ///< [m]
  double radius = 4.0e-3;          ///< [m] lumen radius
  double wall_thickness = 0.4e-3;  ///< [m]
  double flow_rate = 0.0;          ///< [m^3/s]
  /// [rad] largest turn of one centerline segment in the arc. A TubeLumen of this polyline is a
  /// union of straight segments, so its wall has a crease every bend_radius * max_arc_step
  /// (1.05 mm at 2 deg and 30 mm) that a rod sliding along the wall feels (docs/physics.md §6);
  /// BendLumen (bend_lumen.hpp) answers the arc exactly and keeps this polyline as its centerline.
  double max_arc_step = 2.0 * kPi / 180.0;
};
Phantom make_bend(const BendParams& p);

/// `aortic-arch`: femoral access, external iliac, descending aorta, arch, and the
/// brachiocephalic trunk, left common carotid and left subclavian arteries, with anatomical
/// dimensions and flows (sources in docs/anatomy.md).
struct AorticArchParams {
  double scale = 1.0;               ///< [-] uniform size scale of the whole tree
  double cardiac_output = 8.33e-5;  ///< [m^3/s] 5 L/min
  double wall_thickness = 0.4e-3;   ///< [m] used for every vessel unless the flag below is set
  /// use per-vessel adult wall thicknesses (docs/anatomy.md) instead of `wall_thickness`
  bool anatomical_wall_thickness = false;
};
Phantom make_aortic_arch(const AorticArchParams& p);

}  // namespace af
