#include "angioforce/vessel/tube_lumen.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

// heap allocation counter of this test executable (alloc_counter.cpp)
#include "../common/alloc_counter.hpp"

namespace af {
namespace {

// every field bit-identical
void expect_same(const LumenSample& a, const LumenSample& b) {
  EXPECT_EQ(a.clearance, b.clearance);
  EXPECT_EQ(a.n_wall, b.n_wall);
  EXPECT_EQ(a.branch_index, b.branch_index);
  EXPECT_EQ(a.arc_length, b.arc_length);
  EXPECT_EQ(a.tangent, b.tangent);
  EXPECT_EQ(a.radius, b.radius);
  EXPECT_EQ(a.wall_thickness, b.wall_thickness);
  EXPECT_EQ(a.flow_along_tangent, b.flow_along_tangent);
}

TEST(StraightTube, ClearanceIsRadiusMinusDistanceToAxis) {
  StraightParams sp;
  sp.flow_rate = 2e-6;
  const Phantom ph = make_straight(sp);
  const TubeLumen lumen(ph.tree);
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> ux(0.001, sp.length - 0.001), ur(0.0, 1.0),
      uphi(0.0, 2.0 * kPi);
  for (int i = 0; i < 2000; ++i) {
    // a point at distance r from the axis, inside or up to 4 mm outside the wall
    const double x = ux(rng), r = (sp.radius + 4e-3) * ur(rng), phi = uphi(rng);
    const Vec3 radial(0.0, std::cos(phi), std::sin(phi));
    const LumenSample s = lumen.query(Vec3(x, 0, 0) + r * radial);
    // closed form: clearance = R - r, wall normal = -radial (toward the axis), exact to rounding
    EXPECT_NEAR(s.clearance, sp.radius - r, 1e-15);
    if (r > 1e-9) {
      EXPECT_NEAR((s.n_wall + radial).norm(), 0.0, 1e-12);
    }
    EXPECT_NEAR(s.arc_length, x, 1e-15);
    EXPECT_EQ(s.branch_index, 0);
    EXPECT_NEAR((s.tangent - Vec3::UnitX()).norm(), 0.0, 1e-15);
    EXPECT_EQ(s.radius, sp.radius);
    EXPECT_EQ(s.wall_thickness, sp.wall_thickness);
    EXPECT_EQ(s.flow_along_tangent, sp.flow_rate);
  }
}

TEST(StraightTube, NormalOnTheAxisIsAUnitVectorOrthogonalToTheTangent) {
  const TubeLumen lumen(make_straight({}).tree);
  const LumenSample s = lumen.query(Vec3(0.05, 0, 0));
  EXPECT_NEAR(s.n_wall.norm(), 1.0, 1e-15);
  EXPECT_NEAR(s.n_wall.dot(s.tangent), 0.0, 1e-15);
}

TEST(StraightTube, OpenEndsExtendByEndExtension) {
  StraightParams sp;
  const Phantom ph = make_straight(sp);
  TubeLumenOptions opt;
  opt.end_extension = 0.02;
  const TubeLumen open(ph.tree, opt);
  // 1 cm before the inlet and 1 cm past the outlet: still inside the straight extension
  EXPECT_NEAR(open.query(Vec3(-0.01, 0, 0)).clearance, sp.radius, 1e-15);
  EXPECT_NEAR(open.query(Vec3(-0.01, 0, 0)).arc_length, -0.01, 1e-15);
  EXPECT_NEAR(open.query(Vec3(sp.length + 0.01, 1e-3, 0)).clearance, sp.radius - 1e-3, 1e-15);
  // 3 cm past the outlet: 1 cm beyond the extension's hemispherical cap centre
  EXPECT_NEAR(open.query(Vec3(sp.length + 0.03, 0, 0)).clearance, sp.radius - 0.01, 1e-15);
  // closed ends: the cap is centred on the end point
  opt.end_extension = 0.0;
  const TubeLumen closed(ph.tree, opt);
  EXPECT_NEAR(closed.query(Vec3(-0.01, 0, 0)).clearance, sp.radius - 0.01, 1e-15);
}

TEST(Stenosis, ThroatRadiusIsOneMinusSeverityTimesR) {
  StenosisParams sp;  // 50 %, 20 mm long at x = 100 mm
  const TubeLumen lumen(make_stenosis(sp).tree);
  const LumenSample throat = lumen.query(Vec3(sp.center, 0, 0));
  EXPECT_NEAR(throat.radius, (1.0 - sp.severity) * sp.radius, 1e-6 * sp.radius);
  EXPECT_NEAR(throat.clearance, (1.0 - sp.severity) * sp.radius, 1e-6 * sp.radius);
  // away from the stenosis the tube has its nominal radius
  for (double x : {0.02, 0.05, 0.089, 0.111, 0.15, 0.19})
    EXPECT_NEAR(lumen.query(Vec3(x, 0, 0)).radius, sp.radius, 1e-12 * sp.radius) << x;
}

TEST(Stenosis, RadiusFollowsTheCosineProfile) {
  StenosisParams sp;
  const TubeLumen lumen(make_stenosis(sp).tree);
  // linear interpolation of the profile with 0.5 mm spacing: error <= h^2/8 max|R''|,
  // max|R''| = R s/2 (2 pi/L)^2
  const double h = 0.5e-3;
  const double k = 2.0 * kPi / sp.stenosis_length;
  const double tol = h * h / 8.0 * sp.radius * sp.severity / 2.0 * k * k + 1e-12;
  for (int i = 0; i <= 200; ++i) {
    const double x = sp.center - 0.5 * sp.stenosis_length + sp.stenosis_length * i / 200.0;
    const double expected =
        sp.radius * (1.0 - 0.5 * sp.severity * (1.0 + std::cos(k * (x - sp.center))));
    EXPECT_NEAR(lumen.query(Vec3(x, 0, 0)).radius, expected, tol) << x;
  }
}

struct BendGeometry {
  BendParams bp;
  double sagitta;    // [m] largest distance between the arc and its chords
  double half_step;  // [rad] half the angle of one arc segment
};

BendGeometry bend_geometry() {
  BendGeometry g;
  const int na = static_cast<int>(std::ceil(g.bp.bend_angle / (2.0 * kPi / 180.0) - 1e-9));
  g.half_step = 0.5 * g.bp.bend_angle / na;
  g.sagitta = g.bp.bend_radius * (1.0 - std::cos(g.half_step));
  return g;
}

// the arc's point at angle th, its outward (away from the bend centre) unit normal and tangent
void arc_frame(const BendParams& bp, double th, Vec3& p, Vec3& n_out, Vec3& t) {
  p = Vec3(bp.inlet_length + bp.bend_radius * std::sin(th), bp.bend_radius * (1 - std::cos(th)), 0);
  n_out = Vec3(std::sin(th), -std::cos(th), 0);
  t = Vec3(std::cos(th), std::sin(th), 0);
}

TEST(Bend, CenterlinePointsHaveClearanceR) {
  const BendGeometry g = bend_geometry();
  const TubeLumen lumen(make_bend(g.bp).tree);
  for (int i = 0; i <= 100; ++i) {
    Vec3 p, n, t;
    arc_frame(g.bp, g.bp.bend_angle * i / 100.0, p, n, t);
    // the polyline's chords lie within the sagitta of the arc
    EXPECT_NEAR(lumen.query(p).clearance, g.bp.radius, g.sagitta + 1e-15) << i;
  }
}

TEST(Bend, ClearanceIsRMinusDistanceFromTheArc) {
  const BendGeometry g = bend_geometry();
  const TubeLumen lumen(make_bend(g.bp).tree);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> uth(0.0, g.bp.bend_angle), ud(-3e-3, 3e-3),
      uphi(0.0, 2 * kPi);
  for (int i = 0; i < 1000; ++i) {
    const double th = uth(rng), d = ud(rng), phi = uphi(rng);
    Vec3 p, n, t;
    arc_frame(g.bp, th, p, n, t);
    // displace by |d| in the normal plane of the arc (in-plane and out-of-plane mixed)
    const Vec3 dir = std::cos(phi) * n + std::sin(phi) * Vec3::UnitZ();
    const LumenSample s = lumen.query(p + d * dir);
    EXPECT_NEAR(s.clearance, g.bp.radius - std::abs(d), g.sagitta + 1e-15);
    // chord tangents differ from the arc tangent by at most half a segment angle, plus, just
    // outside a polygon vertex (where both chords tie), the vertex wedge's share |d|/R_b of it
    EXPECT_GE(s.tangent.dot(t), std::cos(g.half_step * (1.0 + std::abs(d) / g.bp.bend_radius)));
    // arc length: inlet plus R_b * theta, within the chord/arc difference and the projection
    EXPECT_NEAR(s.arc_length, g.bp.inlet_length + g.bp.bend_radius * th, 5e-5);
  }
}

TEST(Bend, OutletIsStraightAlongTheExitDirection) {
  const BendGeometry g = bend_geometry();
  const TubeLumen lumen(make_bend(g.bp).tree);
  Vec3 e, n, t;
  arc_frame(g.bp, g.bp.bend_angle, e, n, t);
  const Vec3 p = e + t * (0.5 * g.bp.outlet_length) + n * 2e-3;
  const LumenSample s = lumen.query(p);
  EXPECT_NEAR(s.clearance, g.bp.radius - 2e-3, 1e-12);
  EXPECT_NEAR((s.tangent - t).norm(), 0.0, 1e-12);
  EXPECT_NEAR((s.n_wall + n).norm(), 0.0, 1e-12);
}

TEST(QueryBatch, HintsDoNotChangeTheAnswer) {
  const Phantom ph = make_bend({});
  const TubeLumen lumen(ph.tree);
  Vec3 lo, hi;
  lumen.bounds(lo, hi);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 4000;
  std::vector<Vec3> pts(n);
  for (Vec3& p : pts)
    p = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng))) * 1.2 - (hi - lo) * 0.1;
  std::vector<LumenSample> a(n), b(n), c(n);
  std::vector<std::int32_t> ha(n, -1), hb, hc(n);
  lumen.query_batch(pts, a, ha);
  // the winners as hints, then nonsense hints: answers bit-identical
  hb = ha;
  lumen.query_batch(pts, b, hb);
  std::uniform_int_distribution<int> useg(-3, lumen.n_segments() + 3);
  for (auto& h : hc) h = useg(rng);
  lumen.query_batch(pts, c, hc);
  for (int i = 0; i < n; ++i) {
    expect_same(a[i], b[i]);
    expect_same(a[i], c[i]);
    EXPECT_EQ(ha[i], hc[i]);
  }
  // and the same as a search over every segment, wherever the index is exact
  for (int i = 0; i < n; ++i)
    if (a[i].clearance > -5e-3) expect_same(a[i], lumen.query_exhaustive(pts[i]));
}

TEST(QueryBatch, AllocatesNothing) {
  const TubeLumen lumen(make_aortic_arch({}).tree);
  Vec3 lo, hi;
  lumen.bounds(lo, hi);
  std::vector<Vec3> pts;
  for (int i = 0; i <= 1000; ++i) pts.push_back(lo + (hi - lo) * (i / 1000.0));
  pts.push_back(Vec3(std::nan(""), 0, 0));
  std::vector<LumenSample> out(pts.size());
  std::vector<std::int32_t> hints(pts.size(), -1);
  EXPECT_EQ(allocations_during([&] {
              lumen.query_batch(pts, out, hints);
              lumen.query_batch(pts, out, hints);
            }),
            0);
}

TEST(QueryBatch, NonFinitePointGivesNonFiniteClearanceWithoutCrashing) {
  const TubeLumen lumen(make_straight({}).tree);
  const LumenSample s = lumen.query(Vec3(std::nan(""), 0, 0));
  EXPECT_FALSE(std::isfinite(s.clearance));
}

TEST(TubeLumen, RejectsBadOptions) {
  TubeLumenOptions opt;
  opt.end_extension = -1.0;
  try {
    TubeLumen lumen(make_straight({}).tree, opt);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("end_extension = -1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace af
