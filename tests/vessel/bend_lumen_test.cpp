// BendLumen, the exact lumen of the `bend` phantom, against the closed form of its torus
// section and straight tubes, and the polyline TubeLumen converging to it as the arc step
// shrinks (docs/anatomy.md §3, bend).
#include "angioforce/vessel/bend_lumen.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "../common/alloc_counter.hpp"

namespace af {
namespace {

// the `bend` scenario's geometry (scenarios/bend.json)
BendParams scenario_bend() {
  BendParams p;
  p.inlet_length = 0.02;
  p.bend_radius = 0.03;
  p.bend_angle = 30.0 * kPi / 180.0;
  p.outlet_length = 0.08;
  p.radius = 4e-3;
  return p;
}

TEST(BendLumen, ArcClearanceIsTheTorusDistance) {
  // a point at angle psi along the arc, at distance rho from its axis in direction alpha about
  // it: clearance R - rho, nearest axis point at psi, tangent (cos psi, sin psi, 0)
  const BendParams p = scenario_bend();
  const BendLumen lumen(p);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> upsi(0.0, p.bend_angle), urho(0.0, p.radius + 1e-3),
      ualpha(0.0, 2.0 * kPi);
  const Vec3 c(p.inlet_length, p.bend_radius, 0.0);
  for (int i = 0; i < 2000; ++i) {
    const double psi = upsi(rng), rho = urho(rng), alpha = ualpha(rng);
    const Vec3 radial(std::sin(psi), -std::cos(psi), 0.0);
    const Vec3 axis = c + p.bend_radius * radial;
    const Vec3 q = axis + rho * (std::cos(alpha) * radial + std::sin(alpha) * Vec3::UnitZ());
    const LumenSample s = lumen.query(q);
    ASSERT_NEAR(s.clearance, p.radius - rho, 1e-12) << "psi " << psi << " rho " << rho;
    EXPECT_NEAR(s.arc_length, p.inlet_length + p.bend_radius * psi, 1e-9);
    EXPECT_NEAR(s.tangent.dot(Vec3(std::cos(psi), std::sin(psi), 0.0)), 1.0, 1e-12);
    if (rho > 1e-6) {
      EXPECT_NEAR(s.n_wall.dot((axis - q).normalized()), 1.0, 1e-9);
    }
    EXPECT_EQ(s.branch_index, 0);
    EXPECT_EQ(s.radius, p.radius);
  }
}

TEST(BendLumen, StraightPiecesAndOpenEnds) {
  const BendParams p = scenario_bend();
  const BendLumen lumen(p, 0.02);
  // inlet, 1 mm off the axis; its open start 10 mm before the access; beyond the extension
  // the hemispherical cap
  EXPECT_NEAR(lumen.query(Vec3(0.01, 0.0, 1e-3)).clearance, p.radius - 1e-3, 1e-15);
  EXPECT_NEAR(lumen.query(Vec3(-0.01, 0.0, 0.0)).clearance, p.radius, 1e-15);
  EXPECT_NEAR(lumen.query(Vec3(-0.021, 0.0, 0.0)).clearance, p.radius - 1e-3, 1e-15);
  EXPECT_NEAR(lumen.query(Vec3(-0.01, 0.0, 0.0)).arc_length, -0.01, 1e-15);
  // outlet: 30 mm along it, 2 mm off the axis in the plane; past its end, inside the extension
  const Vec3 e(p.inlet_length + p.bend_radius * std::sin(p.bend_angle),
               p.bend_radius * (1.0 - std::cos(p.bend_angle)), 0.0);
  const Vec3 t(std::cos(p.bend_angle), std::sin(p.bend_angle), 0.0), nrm(-t.y(), t.x(), 0.0);
  const double arc = p.inlet_length + p.bend_radius * p.bend_angle;
  const LumenSample so = lumen.query(e + 0.03 * t + 2e-3 * nrm);
  EXPECT_NEAR(so.clearance, p.radius - 2e-3, 1e-15);
  EXPECT_NEAR(so.arc_length, arc + 0.03, 1e-12);
  EXPECT_NEAR(lumen.query(e + (p.outlet_length + 0.01) * t).clearance, p.radius, 1e-15);
  EXPECT_NEAR(lumen.query(e + (p.outlet_length + 0.025) * t).clearance, p.radius - 5e-3, 1e-12);
  // closed ends: the cap starts at the ends
  const BendLumen closed(p, 0.0);
  EXPECT_NEAR(closed.query(Vec3(-1e-3, 0.0, 0.0)).clearance, p.radius - 1e-3, 1e-15);
  // a non-finite point gets a non-finite clearance
  EXPECT_FALSE(std::isfinite(lumen.query(Vec3(NAN, 0.0, 0.0)).clearance));
}

TEST(BendLumen, ThePolylineTubeConvergesToIt) {
  // the polyline of chords lies inside the arc: its clearance differs from the exact one by at
  // most the chord's sagitta R_b (1 - cos(step / 2)) (4.6 um at 2 deg, 0.07 um at 0.25 deg)
  BendParams p = scenario_bend();
  const BendLumen exact(p);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-0.01, 0.12), uy(-0.01, 0.06), uz(-5e-3, 5e-3);
  for (const double step_deg : {2.0, 0.25}) {
    p.max_arc_step = step_deg * kPi / 180.0;
    const TubeLumen poly(make_bend(p).tree);
    const double sagitta = p.bend_radius * (1.0 - std::cos(0.5 * p.max_arc_step));
    double worst = 0.0;
    int inside = 0;
    for (int i = 0; i < 20000; ++i) {
      const Vec3 q(ux(rng), uy(rng), uz(rng));
      const LumenSample a = exact.query(q);
      if (a.clearance < -1e-3) continue;  // near or inside the lumen only
      ++inside;
      worst = std::max(worst, std::abs(poly.query(q).clearance - a.clearance));
    }
    std::printf(
        "measured: %.2f deg arc step: largest |clearance difference| %.3g m over %d "
        "points (sagitta %.3g m)\n",
        step_deg, worst, inside, sagitta);
    EXPECT_GT(inside, 1000);
    EXPECT_LE(worst, sagitta + 1e-12) << step_deg;
  }
}

TEST(BendLumen, QueryBatchAllocatesNothing) {
  const BendLumen lumen(scenario_bend());
  std::vector<Vec3> pts(200);
  for (int i = 0; i < 200; ++i) pts[i] = Vec3(0.0006 * i, 0.0, 0.0);
  std::vector<LumenSample> out(200);
  std::vector<std::int32_t> hints(200, -1);
  EXPECT_EQ(allocations_during([&] {
              for (int k = 0; k < 100; ++k) lumen.query_batch(pts, out, hints);
            }),
            0);
}

TEST(BendLumen, BadParametersNameThemselves) {
  BendParams p = scenario_bend();
  p.radius = 0.04;
  try {
    BendLumen l(p);
    FAIL() << "accepted radius >= bend_radius";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bend: radius"), std::string::npos) << e.what();
  }
  EXPECT_THROW(BendLumen(scenario_bend(), -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace af
