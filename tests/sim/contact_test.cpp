// The engine in a vessel: contact, friction (capstan), blood flow and viscous drag against closed
// forms, no tunnelling, stability and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "angioforce/forces/forces.hpp"
#include "angioforce/sim/model.hpp"
#include "angioforce/sim/simulate.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace af {
namespace {

ModelSpec spec_for(const Phantom& ph, const char* preset, double length, int nodes) {
  ModelSpec spec;
  spec.lumen = std::make_shared<TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = instrument_preset(preset);
  spec.instrument.length = length;
  spec.instrument.n_nodes = nodes;
  return spec;
}

TEST(StraightTube, InstrumentOnTheAxisFeelsNoWall) {
  StraightParams sp;
  sp.radius = 4e-3;
  const Model m = build_model(spec_for(make_straight(sp), "paper-guidewire", 0.2, 101));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  for (int j = 1; j <= 3000; ++j) {
    step(m, s, w, DeviceInput{j * 5e-5, 0.0});
    ASSERT_EQ(s.report.contacts, 0) << "at step " << j;
    ASSERT_EQ(s.report.f_collision, 0.0);
    ASSERT_EQ(s.report.f_friction, 0.0);
  }
  EXPECT_NEAR(s.report.p_tip.y(), 0.0, 1e-12);
}

TEST(StraightTube, BloodForceIsPoiseuilleOnTheImmersedLength) {
  // F_b = 8 eta Q r^2 L / R^4 for immersed length L (eq. 7-9 with F_b = dP S)
  StraightParams sp;
  sp.radius = 4e-3;
  sp.flow_rate = 5.0 / 60.0 * 1e-3;  // 5 L/min
  const Model m = build_model(spec_for(make_straight(sp), "paper-guidewire", 0.2, 101));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double eta = m.spec.forces.blood.viscosity;
  const double r = m.spec.instrument.radius;
  for (const double depth : {0.0337, 0.08, 0.15}) {
    feed_to(m, s, w, DeviceInput{depth, 0.0}, 0.3);
    const double expected = 8.0 * eta * sp.flow_rate * r * r * depth / std::pow(sp.radius, 4);
    EXPECT_NEAR(s.report.f_blood, expected, 1e-9 * expected) << "immersed " << depth << " m";
  }
}

TEST(StraightTube, ViscousDragIsStokesOnTheMovingLength) {
  // still blood, rod pushed at v: F_v = 6 pi eta v L on the immersed length L (eq. 11)
  StraightParams sp;
  sp.radius = 4e-3;
  const Model m = build_model(spec_for(make_straight(sp), "paper-guidewire", 0.2, 101));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double v = 0.05;
  feed_to(m, s, w, DeviceInput{0.05, 0.0}, 1.0);
  double q = 0.05;
  for (int j = 0; j < 400; ++j) {
    q += v * m.spec.dt;
    step(m, s, w, DeviceInput{q, 0.0});
  }
  const double expected = 6.0 * kPi * m.spec.forces.blood.viscosity * v * q;
  EXPECT_NEAR(s.report.f_viscous, expected, 0.01 * expected);
}

// Capstan: a thin wire wrapped around the inside of a bend of angle theta, held at the tip with
// tension T and pulled back at the proximal end: T_pull = T e^{mu theta}.
double capstan_ratio(double mu, double theta) {
  BendParams bp;
  bp.inlet_length = 0.04;
  bp.bend_radius = 0.03;
  bp.bend_angle = theta;
  bp.outlet_length = 0.12;
  bp.radius = 2e-3;
  const Phantom ph = make_bend(bp);
  ModelSpec spec = spec_for(ph, "guidewire-035", 0.3, 301);
  spec.instrument.radius = 0.25e-3;
  spec.instrument.young_modulus = 1e9;  // soft: bending load << tension
  spec.forces.friction.mu = mu;
  spec.forces.collision.max_deformation = 1e-4;
  spec.forces.collision.stiff_wall_stiffness = 1e6;
  spec.forces.blood.viscosity = 0.0;
  const Model m = build_model(spec);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double arc = bp.bend_radius * theta;
  const double depth = bp.inlet_length + arc + 0.07;
  feed_to(m, s, w, DeviceInput{depth, 0.0}, depth / 0.05);
  // tip tension along the outlet direction, then pull back at 5 mm/s
  const double tension = 0.5;
  const Vec3 outlet(std::cos(theta), std::sin(theta), 0.0);
  s.f_applied.back() = tension * outlet;
  double q = depth;
  for (int j = 0; j < 1500; ++j) step(m, s, w, DeviceInput{q, 0.0});
  double pull = 0.0;
  int samples = 0;
  for (int j = 0; j < 4000; ++j) {
    q -= 5e-3 * m.spec.dt;
    step(m, s, w, DeviceInput{q, 0.0});
    if (j >= 2000) {
      pull += -s.report.f_proximal;
      ++samples;
    }
  }
  return pull / samples / tension;
}

TEST(Capstan, TensionRatioIsExpMuTheta) {
  for (const double mu : {0.1, 0.3}) {
    for (const double theta : {kPi / 3.0, 2.0 * kPi / 3.0}) {
      const double expected = std::exp(mu * theta);
      const double ratio = capstan_ratio(mu, theta);
      std::printf("measured: capstan mu %.1f theta %.0f deg: %.4f (e^mu theta %.4f)\n", mu,
                  theta * 180.0 / kPi, ratio, expected);
      EXPECT_NEAR(ratio, expected, 0.05 * expected) << "mu " << mu << " theta " << theta;
    }
  }
}

TEST(Bend, NoTunnellingAtClinicalSpeed) {
  // 0.1 m/s, the top of the clinical range: every node stays inside the lumen
  const Phantom ph = make_bend(BendParams{});
  const Model m = build_model(spec_for(ph, "paper-catheter", 0.2, 200));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  double worst = 1.0;
  for (int j = 1; j <= 1200; ++j) {
    step(m, s, w, DeviceInput{j * 1e-4, 0.0});
    for (int i = 0; i < m.n_nodes; ++i) {
      if (i * m.h < (m.n_nodes - 1) * m.h - s.report.insertion) continue;  // in the sheath
      worst = std::min(worst, m.spec.lumen->query(s.x[i]).clearance);
    }
  }
  EXPECT_GT(s.report.contacts, 0);
  EXPECT_GT(worst, 0.0) << "a node left the lumen";
}

TEST(Bend, StableAtAndBelowOneMillisecond) {
  const Phantom ph = make_bend(BendParams{});
  std::vector<double> finals;
  for (const double dt : {1e-3, 5e-4, 2.5e-4}) {
    ModelSpec spec = spec_for(ph, "paper-catheter", 0.2, 200);
    spec.dt = dt;
    const Model m = build_model(spec);
    const auto reports = simulate(m, make_constant_speed(0.01, 8.0));
    for (const auto& r : reports) {
      ASSERT_FALSE(r.events & kEventNonFinite) << "dt " << dt << " t " << r.t;
      ASSERT_TRUE(std::isfinite(r.f_proximal));
    }
    finals.push_back(reports.back().f_proximal);
  }
  // the same physics at every dt: the final proximal force agrees within 5 %
  EXPECT_NEAR(finals[1], finals[0], 0.05 * std::abs(finals[0]));
  EXPECT_NEAR(finals[2], finals[0], 0.05 * std::abs(finals[0]));
}

TEST(Bend, TwoRunsAreBitIdentical) {
  const Phantom ph = make_bend(BendParams{});
  const Model m = build_model(spec_for(ph, "paper-catheter", 0.2, 150));
  const auto a = simulate(m, make_constant_speed(0.01, 6.0));
  const auto b = simulate(m, make_constant_speed(0.01, 6.0));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t j = 0; j < a.size(); ++j) {
    ASSERT_EQ(a[j].f_proximal, b[j].f_proximal) << j;
    ASSERT_EQ(a[j].f_fused, b[j].f_fused) << j;
    ASSERT_EQ(a[j].p_tip, b[j].p_tip) << j;
  }
}

}  // namespace
}  // namespace af

namespace af {
namespace {

// the `bend` scenario's geometry and push (scenarios/bend.json, docs/anatomy.md)
double mean_proximal_force_on_bend(int nodes) {
  BendParams bp;
  bp.inlet_length = 0.02;
  bp.bend_radius = 0.03;
  bp.bend_angle = 30.0 * kPi / 180.0;
  bp.outlet_length = 0.08;
  bp.radius = 4e-3;
  const Model m = build_model(spec_for(make_bend(bp), "paper-catheter", 0.2, nodes));
  const auto reports = simulate(m, make_constant_speed(0.005, 24.0), {{}, 10});
  double sum = 0.0;
  int count = 0;
  for (const auto& r : reports) {
    if (r.t < 6.0) continue;
    sum += r.f_proximal;
    ++count;
  }
  return sum / count;
}

TEST(Convergence, ProximalForceOnBendChangesLessThanTwoPercentWhenNodesDouble) {
  const double coarse = mean_proximal_force_on_bend(200);
  const double fine = mean_proximal_force_on_bend(400);
  ASSERT_GT(coarse, 0.0);
  std::printf("measured: bend mean f_proximal 200 nodes %.5f N, 400 nodes %.5f N (%+.2f %%)\n",
              coarse, fine, 100.0 * (fine - coarse) / coarse);
  EXPECT_NEAR(fine, coarse, 0.02 * std::abs(fine))
      << "200 nodes " << coarse << " N, 400 nodes " << fine << " N";
}

}  // namespace
}  // namespace af
