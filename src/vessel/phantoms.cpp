#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "angioforce/vessel/tube_lumen.hpp"

namespace af {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

// phantom parameters are validated up front so that a bad value names itself
void require(bool ok, const char* phantom, const char* field, double value, const char* rule) {
  if (!ok)
    throw std::invalid_argument(std::string(phantom) + ": " + field + " = " + num(value) + " " +
                                rule);
}
void require_positive(const char* phantom, const char* field, double value) {
  require(std::isfinite(value) && value > 0.0, phantom, field, value, "must be finite and > 0");
}
void require_nonnegative(const char* phantom, const char* field, double value) {
  require(std::isfinite(value) && value >= 0.0, phantom, field, value, "must be finite and >= 0");
}

// append a point with its radius and wall thickness
void push(Branch& b, const Vec3& p, double r, double w) {
  b.points.push_back(p);
  b.radius.push_back(r);
  b.wall_thickness.push_back(w);
}

// number of equal pieces of at most `max_piece` covering `length` (at least 1)
int pieces(double length, double max_piece) {
  return std::max(1, static_cast<int>(std::ceil(length / max_piece - 1e-9)));
}

// inlet/outlet tubes are sampled at this spacing (straight, so only for arc-length granularity)
constexpr double kStraightSpacing = 0.01;  // [m]

}  // namespace

Phantom make_straight(const StraightParams& p) {
  require_positive("straight", "length", p.length);
  require_positive("straight", "radius", p.radius);
  require_positive("straight", "wall_thickness", p.wall_thickness);
  require_nonnegative("straight", "flow_rate", p.flow_rate);

  Phantom ph;
  Branch b;
  b.name = "tube";
  const int n = pieces(p.length, kStraightSpacing);
  for (int i = 0; i <= n; ++i)
    push(b, Vec3(p.length * static_cast<double>(i) / n, 0.0, 0.0), p.radius, p.wall_thickness);
  b.flow_rate = p.flow_rate;
  ph.tree.branches.push_back(std::move(b));
  ph.access = AccessPort{Vec3::Zero(), Vec3::UnitX()};
  ph.description = "straight tube, R = " + num(p.radius * 1e3) + " mm, " + num(p.length * 1e3) +
                   " mm long along +x, access at the origin";
  validate(ph.tree);
  return ph;
}

Phantom make_stenosis(const StenosisParams& p) {
  require_positive("stenosis", "length", p.length);
  require_positive("stenosis", "radius", p.radius);
  require_positive("stenosis", "wall_thickness", p.wall_thickness);
  require(std::isfinite(p.severity) && p.severity >= 0.0 && p.severity <= 0.95, "stenosis",
          "severity", p.severity, "must be in [0, 0.95]");
  require_positive("stenosis", "stenosis_length", p.stenosis_length);
  require(std::isfinite(p.center) && p.center - 0.5 * p.stenosis_length > 0.0 &&
              p.center + 0.5 * p.stenosis_length < p.length,
          "stenosis", "center", p.center, "must leave the stenosis inside (0, length)");
  require_nonnegative("stenosis", "flow_rate", p.flow_rate);

  // radius profile: R (1 - severity (1 + cos(2 pi (x - center) / L)) / 2) inside the stenosis
  const double x0 = p.center - 0.5 * p.stenosis_length, x1 = p.center + 0.5 * p.stenosis_length;
  auto radius_at = [&](double x) {
    if (x <= x0 || x >= x1) return p.radius;
    const double c = std::cos(2.0 * kPi * (x - p.center) / p.stenosis_length);
    return p.radius * (1.0 - 0.5 * p.severity * (1.0 + c));
  };

  Phantom ph;
  Branch b;
  b.name = "tube";
  // coarse before, 0.5 mm (an even number of pieces, so the throat is a point) inside, coarse
  const int n0 = pieces(x0, kStraightSpacing);
  for (int i = 0; i < n0; ++i) {
    const double x = x0 * static_cast<double>(i) / n0;
    push(b, Vec3(x, 0, 0), radius_at(x), p.wall_thickness);
  }
  int ns = pieces(p.stenosis_length, 0.5e-3);
  ns += ns % 2;
  for (int i = 0; i < ns; ++i) {
    const double x = i == ns / 2 ? p.center : x0 + p.stenosis_length * static_cast<double>(i) / ns;
    push(b, Vec3(x, 0, 0), radius_at(x), p.wall_thickness);
  }
  const int n1 = pieces(p.length - x1, kStraightSpacing);
  for (int i = 0; i <= n1; ++i) {
    const double x = x1 + (p.length - x1) * static_cast<double>(i) / n1;
    push(b, Vec3(x, 0, 0), radius_at(x), p.wall_thickness);
  }
  b.flow_rate = p.flow_rate;
  ph.tree.branches.push_back(std::move(b));
  ph.access = AccessPort{Vec3::Zero(), Vec3::UnitX()};
  ph.description = "straight tube R = " + num(p.radius * 1e3) + " mm with a " +
                   num(p.severity * 100.0) + " % cosine stenosis " + num(p.stenosis_length * 1e3) +
                   " mm long at x = " + num(p.center * 1e3) + " mm";
  validate(ph.tree);
  return ph;
}

Phantom make_bend(const BendParams& p) {
  require_positive("bend", "inlet_length", p.inlet_length);
  require_positive("bend", "bend_radius", p.bend_radius);
  require(std::isfinite(p.bend_angle) && p.bend_angle > 0.0 && p.bend_angle <= kPi, "bend",
          "bend_angle", p.bend_angle, "rad must be in (0, pi]");
  require_positive("bend", "outlet_length", p.outlet_length);
  require_positive("bend", "radius", p.radius);
  require(p.radius < p.bend_radius, "bend", "radius", p.radius,
          "m must be smaller than bend_radius");
  require_positive("bend", "wall_thickness", p.wall_thickness);
  require(std::isfinite(p.max_arc_step) && p.max_arc_step >= 1e-4 && p.max_arc_step <= kPi, "bend",
          "max_arc_step", p.max_arc_step, "rad must be in [1e-4, pi]");
  require_nonnegative("bend", "flow_rate", p.flow_rate);

  Phantom ph;
  Branch b;
  b.name = "bend";
  const double r = p.radius, w = p.wall_thickness;

  // straight inlet along +x
  const int ni = pieces(p.inlet_length, kStraightSpacing);
  for (int i = 0; i < ni; ++i)
    push(b, Vec3(p.inlet_length * static_cast<double>(i) / ni, 0, 0), r, w);

  // circular arc about (inlet_length, bend_radius, 0), turning toward +y, <= max_arc_step per
  // segment
  const int na = pieces(p.bend_angle, p.max_arc_step);
  for (int i = 0; i < na; ++i) {
    const double th = p.bend_angle * static_cast<double>(i) / na;
    push(b,
         Vec3(p.inlet_length + p.bend_radius * std::sin(th), p.bend_radius * (1.0 - std::cos(th)),
              0),
         r, w);
  }

  // straight outlet along the bend's exit direction
  const Vec3 e(p.inlet_length + p.bend_radius * std::sin(p.bend_angle),
               p.bend_radius * (1.0 - std::cos(p.bend_angle)), 0);
  const Vec3 t(std::cos(p.bend_angle), std::sin(p.bend_angle), 0);
  const int no = pieces(p.outlet_length, kStraightSpacing);
  for (int i = 0; i <= no; ++i)
    push(b, e + t * (p.outlet_length * static_cast<double>(i) / no), r, w);

  b.flow_rate = p.flow_rate;
  ph.tree.branches.push_back(std::move(b));
  ph.access = AccessPort{Vec3::Zero(), Vec3::UnitX()};
  ph.description = "paper Fig. 8 bend: " + num(p.inlet_length * 1e3) + " mm inlet, " +
                   num(std::round(p.bend_angle * 180.0 / kPi * 100.0) / 100.0) +
                   " deg bend of centerline radius " + num(p.bend_radius * 1e3) + " mm, " +
                   num(p.outlet_length * 1e3) + " mm outlet, R = " + num(p.radius * 1e3) + " mm";
  validate(ph.tree);
  return ph;
}

namespace {

// ---- aortic arch -------------------------------------------------------------------------
// Geometry in millimetres in a patient frame (LPS, as CT uses): +x toward the patient's left,
// +y posterior, +z superior; the aortic bifurcation is near the origin. Dimensions, flows and
// their sources: docs/anatomy.md.

/// A control point of a smooth centerline: position [mm], lumen radius [mm] on the side toward
/// the previous control point and toward the next (they differ only at a junction where the
/// calibre changes), and the sampling step [mm] of the span toward the next point.
struct Ctrl {
  Vec3 p;
  double r_in;
  double r_out;
  double step;
};
Ctrl ctrl(double x, double y, double z, double r, double step, double r_out = -1.0) {
  return Ctrl{Vec3(x, y, z), r, r_out > 0.0 ? r_out : r, step};
}

/// Centripetal Catmull-Rom point between p1 and p2 at t in [0, 1] (Barry-Goldman pyramid);
/// the centripetal knots (alpha = 1/2) never form cusps or self-intersections within a span.
Vec3 catmull_rom(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, double t) {
  const double t0 = 0.0;
  const double t1 = t0 + std::sqrt((p1 - p0).norm());
  const double t2 = t1 + std::sqrt((p2 - p1).norm());
  const double t3 = t2 + std::sqrt((p3 - p2).norm());
  const double u = t1 + t * (t2 - t1);
  const Vec3 a1 = ((t1 - u) * p0 + (u - t0) * p1) / (t1 - t0);
  const Vec3 a2 = ((t2 - u) * p1 + (u - t1) * p2) / (t2 - t1);
  const Vec3 a3 = ((t3 - u) * p2 + (u - t2) * p3) / (t3 - t2);
  const Vec3 b1 = ((t2 - u) * a1 + (u - t0) * a2) / (t2 - t0);
  const Vec3 b2 = ((t3 - u) * a2 + (u - t1) * a3) / (t3 - t1);
  return ((t2 - u) * b1 + (u - t1) * b2) / (t2 - t1);
}

/// A sampled smooth curve through the control points; `at[k]` is the sample index of control
/// point k. The end tangents come from reflecting the neighbour through the end point.
struct Curve {
  std::vector<Vec3> p;        // [mm]
  std::vector<double> r;      // [mm] radius toward the next sample
  std::vector<double> r_end;  // [mm] radius toward the previous sample
  std::vector<std::size_t> at;
};
Curve sample_curve(const std::vector<Ctrl>& c) {
  Curve out;
  const std::size_t n = c.size();
  auto cp = [&](long k) -> Vec3 {
    if (k < 0) return 2.0 * c[0].p - c[1].p;
    if (k >= static_cast<long>(n)) return 2.0 * c[n - 1].p - c[n - 2].p;
    return c[static_cast<std::size_t>(k)].p;
  };
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const long kk = static_cast<long>(k);
    const int m = pieces((c[k + 1].p - c[k].p).norm(), c[k].step);
    out.at.push_back(out.p.size());
    for (int i = 0; i < m; ++i) {
      const double t = static_cast<double>(i) / m;
      out.p.push_back(i == 0 ? c[k].p : catmull_rom(cp(kk - 1), cp(kk), cp(kk + 1), cp(kk + 2), t));
      const double r = c[k].r_out + t * (c[k + 1].r_in - c[k].r_out);
      out.r.push_back(r);
      out.r_end.push_back(i == 0 ? c[k].r_in : r);
    }
  }
  out.at.push_back(out.p.size());
  out.p.push_back(c[n - 1].p);
  out.r.push_back(c[n - 1].r_out);
  out.r_end.push_back(c[n - 1].r_in);
  return out;
}

/// One vessel of the arch phantom before scaling: its samples [mm], flow, topology.
struct VesselSpec {
  const char* name;
  double flow_fraction;  // [-] of the cardiac output
  int flow_direction;
  int parent;
  double wall_mm;  // [mm] typical adult wall thickness (used with the anatomical flag)
};

}  // namespace

Phantom make_aortic_arch(const AorticArchParams& p) {
  require_positive("aortic-arch", "scale", p.scale);
  require_nonnegative("aortic-arch", "cardiac_output", p.cardiac_output);
  require_positive("aortic-arch", "wall_thickness", p.wall_thickness);

  // the route of the instrument, from the right common femoral access up the external and
  // common iliac, the abdominal and thoracic aorta, over an oblique arch (width 70 mm between
  // the ascending and descending aorta, height 40 mm) down the ascending aorta to the root.
  // Junction control points (where a side branch leaves) split the route into branches.
  const double kA = 2.0, kD = 3.0, kF = 3.0;  // [mm] sampling: arch, descending, iliofemoral
  const Vec3 arch_base(40.0, 57.0, 0.0);      // [mm] ascending -> descending, at the base
  const Vec3 arch_c(7.5, 0.0, 330.0);         // [mm] centre of the base line
  const Vec3 arch_u = arch_base.normalized();
  const double arch_w2 = 0.5 * arch_base.norm(), arch_h = 40.0;  // [mm] half width, height
  auto arch_pt = [&](double deg, double r) {
    const double ph = deg * kPi / 180.0;
    const Vec3 q = arch_c + arch_w2 * std::cos(ph) * arch_u + arch_h * std::sin(ph) * Vec3::UnitZ();
    return Ctrl{q, r, r, kA};
  };
  const std::vector<Ctrl> route = {
      ctrl(-80, -38, -165, 4.5, kF),  // 0 right common femoral artery, access
      ctrl(-78, -30, -125, 4.3, kF),  // 1 inguinal ligament: CFA -> external iliac
      ctrl(-62, -10, -88, 4.0, kF),   // 2
      ctrl(-35, 8, -52, 4.5, kF),     // 3 iliac bifurcation (internal iliac)
      ctrl(-16, 8, -24, 5.0, kF),     // 4 common iliac flares into the aortic bifurcation
      ctrl(0, 5, 0, 7.0, kD),         // 5 aortic bifurcation (left common iliac)
      ctrl(0, 8, 50, 8.5, kD),        // 6
      ctrl(0, 10, 100, 9.5, kD),      // 7 renal arteries
      ctrl(0, 10, 113, 10.0, kD),     // 8 superior mesenteric artery
      ctrl(0, 12, 125, 10.5, kD),     // 9 celiac trunk (aortic hiatus)
      ctrl(6, 21, 190, 11.5, kD),     // 10
      ctrl(18, 28, 255, 12.0, kD),    // 11
      ctrl(26, 29, 300, 12.5, kA),    // 12 isthmus
      arch_pt(0, 12.8),               // 13 top of the descending aorta
      arch_pt(12.5, 12.9),            // 14
      arch_pt(25, 13.0),              // 15
      arch_pt(37.5, 13.0),            // 16
      arch_pt(50, 13.0),              // 17 left subclavian artery
      arch_pt(62.5, 13.5),            // 18
      arch_pt(75, 14.0),              // 19 left common carotid artery
      arch_pt(87.5, 14.5),            // 20
      arch_pt(100, 15.0),             // 21 brachiocephalic trunk
      arch_pt(112.5, 15.2),           // 22
      arch_pt(125, 15.4),             // 23
      arch_pt(137.5, 15.5),           // 24
      arch_pt(150, 15.5),             // 25
      arch_pt(162.5, 15.5),           // 26
      arch_pt(180, 15.5),             // 27 top of the ascending aorta
      ctrl(-12, -28, 312, 15.5, kA),  // 28
      ctrl(-8, -25, 298, 16.0, kA),   // 29
      ctrl(-3, -21, 288, 16.5, kA),   // 30 aortic root (sinuses of Valsalva)
  };
  const Curve rc = sample_curve(route);

  // side branches: control points relative to their origin on the route [mm]
  struct Side {
    std::size_t at;  // route control point where it leaves
    std::vector<Ctrl> c;
  };
  auto side = [&](std::size_t at, std::vector<Ctrl> rel) {
    for (Ctrl& q : rel) q.p += route[at].p;
    return Side{at, std::move(rel)};
  };
  const Side r_internal_iliac = side(3, {ctrl(0, 0, 0, 3.0, kF), ctrl(-2, 12, -20, 3.0, kF),
                                         ctrl(-6, 25, -38, 2.9, kF), ctrl(-12, 32, -55, 2.8, kF)});
  const Side l_common_iliac =
      side(5, {ctrl(0, 0, 0, 5.5, kF), ctrl(16, 3, -28, 5.0, kF), ctrl(33, 5, -55, 5.0, kF)});
  const Side r_renal = side(7, {ctrl(0, 0, 0, 2.8, 2.0), ctrl(-20, 5, -3, 2.8, 2.0),
                                ctrl(-45, 12, -10, 2.7, 2.0), ctrl(-60, 18, -15, 2.6, 2.0)});
  const Side l_renal = side(7, {ctrl(0, 0, 0, 2.8, 2.0), ctrl(20, 5, -3, 2.8, 2.0),
                                ctrl(40, 10, -8, 2.7, 2.0), ctrl(50, 14, -12, 2.6, 2.0)});
  const Side sma =
      side(8, {ctrl(0, 0, 0, 3.3, 2.0), ctrl(0, -12, -2, 3.3, 2.0), ctrl(0, -28, -12, 3.2, 2.0),
               ctrl(-2, -38, -40, 3.1, 2.0), ctrl(-4, -42, -70, 3.0, 2.0)});
  const Side celiac = side(9, {ctrl(0, 0, 0, 3.5, 2.0), ctrl(0, -12, 1, 3.5, 2.0),
                               ctrl(0, -22, 2, 3.4, 2.0), ctrl(-3, -28, 2, 3.3, 2.0)});
  const Side lsa =
      side(17, {ctrl(0, 0, 0, 5.0, 2.0), ctrl(6, 2, 22, 4.8, 2.0), ctrl(18, 3, 38, 4.6, 2.0),
                ctrl(38, 2, 46, 4.4, 2.0), ctrl(55, 0, 45, 4.25, 2.0)});
  const Side lcca = side(19, {ctrl(0, 0, 0, 3.75, 2.0), ctrl(2, -2, 25, 3.6, 2.0),
                              ctrl(6, -6, 55, 3.5, 2.0), ctrl(10, -8, 90, 3.4, 2.0)});
  const Side bct = side(21, {ctrl(0, 0, 0, 6.5, 2.0), ctrl(-5, -3, 20, 6.3, 2.0),
                             ctrl(-13, -6, 38, 6.1, 2.0), ctrl(-20, -8, 48, 6.0, 2.0)});

  // the tree: route pieces (flow from the heart toward the femoral access: direction -1) and
  // side branches (flow away from the route: +1); fractions of the cardiac output
  struct Piece {
    VesselSpec spec;
    std::size_t from, to;  // route control points, or
    const Side* side;      // a side branch
  };
  const std::vector<Piece> pieces_ = {
      {{"right-external-iliac", 0.09, -1, -1, 1.0}, 0, 3, nullptr},
      {{"right-common-iliac", 0.14, -1, 0, 1.2}, 3, 5, nullptr},
      {{"right-internal-iliac", 0.05, +1, 0, 0.9}, 0, 0, &r_internal_iliac},
      {{"infrarenal-aorta", 0.28, -1, 1, 1.8}, 5, 7, nullptr},
      {{"left-common-iliac", 0.14, +1, 1, 1.2}, 0, 0, &l_common_iliac},
      {{"juxtarenal-aorta", 0.48, -1, 3, 1.8}, 7, 8, nullptr},
      {{"right-renal", 0.10, +1, 3, 0.9}, 0, 0, &r_renal},
      {{"left-renal", 0.10, +1, 3, 0.9}, 0, 0, &l_renal},
      {{"visceral-aorta", 0.58, -1, 5, 1.8}, 8, 9, nullptr},
      {{"superior-mesenteric", 0.10, +1, 5, 0.9}, 0, 0, &sma},
      {{"descending-thoracic-aorta", 0.70, -1, 8, 2.0}, 9, 17, nullptr},
      {{"celiac-trunk", 0.12, +1, 8, 0.9}, 0, 0, &celiac},
      {{"distal-arch", 0.775, -1, 10, 2.0}, 17, 19, nullptr},
      {{"left-subclavian", 0.075, +1, 10, 1.0}, 0, 0, &lsa},
      {{"proximal-arch", 0.85, -1, 12, 2.0}, 19, 21, nullptr},
      {{"left-common-carotid", 0.075, +1, 12, 0.9}, 0, 0, &lcca},
      {{"ascending-aorta", 1.00, -1, 14, 2.0}, 21, 30, nullptr},
      {{"brachiocephalic-trunk", 0.15, +1, 14, 1.2}, 0, 0, &bct},
  };

  const double mm = 1e-3 * p.scale;  // [m] per model millimetre
  Phantom ph;
  for (const Piece& pc : pieces_) {
    Branch b;
    b.name = pc.spec.name;
    const double w = p.anatomical_wall_thickness ? pc.spec.wall_mm * 1e-3 : p.wall_thickness;
    if (pc.side == nullptr) {
      const std::size_t i0 = rc.at[pc.from], i1 = rc.at[pc.to];
      for (std::size_t i = i0; i <= i1; ++i)
        push(b, rc.p[i] * mm, (i == i1 ? rc.r_end[i] : rc.r[i]) * mm, w);
    } else {
      const Curve sc = sample_curve(pc.side->c);
      for (std::size_t i = 0; i < sc.p.size(); ++i)
        push(b, sc.p[i] * mm, (i + 1 == sc.p.size() ? sc.r_end[i] : sc.r[i]) * mm, w);
    }
    b.flow_rate = pc.spec.flow_fraction * p.cardiac_output;
    b.flow_direction = pc.spec.flow_direction;
    b.parent_index = pc.spec.parent;
    ph.tree.branches.push_back(std::move(b));
  }
  // every child leaves at its parent's end (the junction control point)
  for (Branch& b : ph.tree.branches)
    if (b.parent_index >= 0)
      b.parent_arc_length =
          branch_length(ph.tree.branches[static_cast<std::size_t>(b.parent_index)]);

  const Branch& root = ph.tree.branches[0];
  ph.access = AccessPort{root.points[0], (root.points[1] - root.points[0]).normalized()};
  ph.description =
      "adult aortic arch: right femoral access, iliac, abdominal and thoracic aorta, oblique arch "
      "with brachiocephalic, left carotid and left subclavian arteries; visceral and iliac "
      "branches as short stubs";
  validate(ph.tree);
  return ph;
}

}  // namespace af
