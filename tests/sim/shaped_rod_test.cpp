// Sections, rest curvature, the material frame and graded nodes against closed forms and exact
// kinematics (docs/physics.md §1, §6).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "angioforce/sim/model.hpp"
#include "angioforce/vessel/tube_lumen.hpp"
#include "test_lumens.hpp"

namespace af {
namespace {

// a wire of `length` with a distal section `tip` and a straight shaft of the same material
ModelSpec free_spec(const Section& tip, double length, int nodes) {
  ModelSpec spec;
  spec.lumen = std::make_shared<test::FreeSpaceLumen>();
  spec.access = {Vec3::Zero(), Vec3::UnitX()};
  spec.instrument.name = "test-shaped";
  spec.instrument.radius = tip.radius;
  spec.instrument.young_modulus = tip.young_modulus;
  spec.instrument.density = tip.density;
  spec.instrument.length = length;
  spec.instrument.n_nodes = nodes;
  Section shaft = tip;
  shaft.shape = RestShape::kStraight;
  shaft.length = length - tip.length;
  spec.instrument.sections = {tip, shaft};
  spec.forces.blood.viscosity = 0.0;
  spec.mass_damping = 60.0;
  return spec;
}

Section steel_section(double length) {
  Section c;
  c.length = length;
  c.radius = 0.5e-3;
  c.young_modulus = 1.0e9;
  c.density = 7800.0;
  return c;
}

void hold(const Model& m, State& s, Workspace& w, double q, double rot, int steps) {
  for (int j = 0; j < steps; ++j) step(m, s, w, DeviceInput{q, rot});
}

// angle between the tip edge and the access direction
double tip_angle(const Model& m, const State& s) {
  const int n = m.n_nodes;
  const Vec3 t = (s.x[n - 1] - s.x[n - 2]).normalized();
  return std::acos(std::clamp(t.dot(m.spec.access.direction), -1.0, 1.0));
}

// direction of the tip's bend in the plane across the access axis [rad]
double bend_plane(const Model& m, const State& s) {
  const Vec3& d = m.spec.access.direction;
  const Vec3 lat = s.x.back() - m.spec.access.point;
  const Vec3 e1 = any_orthogonal(d);
  const Vec3 e2 = d.cross(e1);
  return std::atan2(lat.dot(e2), lat.dot(e1));
}

TEST(ShapedTip, FreeAngledTipTakesItsRestAngle) {
  // 45 deg spread over 4 mm, centred 5 mm from the tip, 1 mm nodes, 50 mm out of the sheath
  Section tip = steel_section(0.03);
  tip.shape = RestShape::kAngled;
  tip.angle = 45.0 * kPi / 180.0;
  tip.angle_distance = 0.005;
  tip.bend_length = 0.004;
  const Model m = build_model(free_spec(tip, 0.1, 101));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{0.05, 0.0}, 0.5);
  hold(m, s, w, 0.05, 0.0, 2000);
  const double angle = tip_angle(m, s);
  std::printf("measured: free angled tip %.4f deg (rest 45 deg)\n", angle * 180.0 / kPi);
  EXPECT_NEAR(angle, tip.angle, 0.02 * tip.angle);
}

TEST(ShapedTip, FreeJTipIsACircularArc) {
  // J of radius 5 mm over 90 deg: the tip sits at (R, R) from the start of the arc
  Section tip = steel_section(0.03);
  tip.shape = RestShape::kJ;
  tip.j_radius = 0.005;
  tip.angle = kPi / 2.0;
  const Model m = build_model(free_spec(tip, 0.1, 201));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double q = 0.04;
  feed_to(m, s, w, DeviceInput{q, 0.0}, 0.5);
  hold(m, s, w, q, 0.0, 3000);
  // the tip edge is the chord of the last 0.5 mm: the rest tangent at its midpoint
  const double rest = tip.angle - 0.5 * m.edge_len.back() / tip.j_radius;
  const double angle = tip_angle(m, s);
  std::printf("measured: free J tip %.4f deg (rest tangent at the tip edge %.4f deg)\n",
              angle * 180.0 / kPi, rest * 180.0 / kPi);
  EXPECT_NEAR(angle, rest, 0.02 * rest);
  // straight part q - R pi/2 along the axis, then the quarter circle: tip at (.. + R, R)
  const double r = tip.j_radius;
  const double straight = q - r * kPi / 2.0;
  const Vec3 lat = s.x.back() - s.x.back().dot(Vec3::UnitX()) * Vec3::UnitX();
  EXPECT_NEAR(s.x.back().x(), straight + r, 0.02 * r);
  EXPECT_NEAR(lat.norm(), r, 0.02 * r);
}

// tip deflection of a circular-arc cantilever (radius R, arc angle b, clamped tangent to its
// chord start) under a small in-plane tip force F toward the centre of curvature, from
// Castigliano: delta = F R^3 / EI * int_0^b (sin b - sin psi)^2 dpsi
double arc_cantilever_deflection(double f, double r, double b, double ei) {
  const double integral = b * std::sin(b) * std::sin(b) - 2.0 * std::sin(b) * (1.0 - std::cos(b)) +
                          0.5 * b - 0.25 * std::sin(2.0 * b);
  return f * r * r * r / ei * integral;
}

TEST(ShapedTip, CurvedCantileverUnderTipLoadMatchesCastigliano) {
  // a 50 mm arc of 60 deg, clamped at the access point
  const double len = 0.05;
  const double b = kPi / 3.0;
  Section tip = steel_section(len);
  tip.shape = RestShape::kJ;
  tip.j_radius = len / b;
  tip.angle = b;
  const Model m = build_model(free_spec(tip, 0.15, 301));
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{len, 0.0}, 0.5);
  hold(m, s, w, len, 0.0, 3000);
  const Vec3 p0 = s.x.back();
  // y: toward the centre of curvature, across the access axis
  const Vec3 d = m.spec.access.direction;
  const Vec3 y = (p0 - p0.dot(d) * d).normalized();
  const double r = tip.j_radius;
  EXPECT_NEAR(p0.dot(d), r * std::sin(b), 0.01 * len);
  EXPECT_NEAR((p0 - p0.dot(d) * d).norm(), r * (1.0 - std::cos(b)), 0.01 * len);
  const double ei = m.bend_stiffness;
  const double unit = arc_cantilever_deflection(1.0, r, b, ei);
  const double f = 0.005 * len / unit;  // 0.5 % of the length
  s.f_applied.back() = f * y;
  hold(m, s, w, len, 0.0, 5000);
  const double delta = (s.x.back() - p0).dot(y);
  const double expected = f * unit;
  std::printf("measured: curved cantilever %.6g m, closed form %.6g m (%+.2f %%)\n", delta,
              expected, 100.0 * (delta - expected) / expected);
  EXPECT_NEAR(delta, expected, 0.02 * expected);
}

TEST(ShapedTip, RotatingTheHandTurnsTheBendPlaneByTheSameAngle) {
  // straight frictionless tube wide enough for the 45 deg tip: the bend plane follows the hand
  StraightParams sp;
  sp.radius = 4e-3;
  const Phantom ph = make_straight(sp);
  Section tip = steel_section(0.03);
  tip.radius = 0.4445e-3;
  tip.shape = RestShape::kAngled;
  tip.angle = 45.0 * kPi / 180.0;
  tip.angle_distance = 0.005;
  tip.bend_length = 0.004;
  ModelSpec spec = free_spec(tip, 0.2, 151);
  spec.lumen = std::make_shared<TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.forces.friction.mu = 0.0;
  const Model m = build_model(spec);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double q = 0.08;
  feed_to(m, s, w, DeviceInput{q, 0.0}, 1.0);
  hold(m, s, w, q, 0.0, 1000);
  const double plane0 = bend_plane(m, s);
  for (const double theta : {0.5 * kPi, kPi, 1.5 * kPi}) {
    feed_to(m, s, w, DeviceInput{q, theta}, 1.0);
    hold(m, s, w, q, theta, 1000);
    double turned = bend_plane(m, s) - plane0;
    while (turned < theta - kPi) turned += 2.0 * kPi;
    while (turned > theta + kPi) turned -= 2.0 * kPi;
    std::printf("measured: hand %.1f deg, bend plane %.3f deg, tip_rotation %.3f deg\n",
                theta * 180.0 / kPi, turned * 180.0 / kPi, s.report.tip_rotation * 180.0 / kPi);
    EXPECT_NEAR(turned, theta, 2.0 * kPi / 180.0);
    EXPECT_NEAR(s.report.tip_rotation, theta, 2.0 * kPi / 180.0);
  }
}

// a soft wire in tension around a bend of angle theta, rotated at the hand: every contact slides
// circumferentially, so the friction torque is mu r sum F_c = mu r T theta
TEST(Torsion, FrictionTorqueInABendIsMuRTTheta) {
  const double mu = 0.2;
  const double theta = kPi / 2.0;
  BendParams bp;
  bp.inlet_length = 0.04;
  bp.bend_radius = 0.03;
  bp.bend_angle = theta;
  bp.outlet_length = 0.12;
  bp.radius = 2e-3;
  const Phantom ph = make_bend(bp);
  ModelSpec spec;
  spec.lumen = std::make_shared<TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = instrument_preset("guidewire-035");
  spec.instrument.length = 0.3;
  spec.instrument.n_nodes = 301;
  spec.instrument.radius = 0.25e-3;
  spec.instrument.young_modulus = 1e9;
  spec.forces.friction.mu = mu;
  spec.forces.collision.max_deformation = 1e-4;
  spec.forces.blood.viscosity = 0.0;
  const Model m = build_model(spec);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  const double depth = bp.inlet_length + bp.bend_radius * theta + 0.07;
  feed_to(m, s, w, DeviceInput{depth, 0.0}, depth / 0.05);
  const double tension = 0.5;
  s.f_applied.back() = tension * Vec3(std::cos(theta), std::sin(theta), 0.0);
  hold(m, s, w, depth, 0.0, 1500);
  // rotate at 8 rad/s: the surface slides at r omega = 2 mm/s >> stick velocity
  const double omega = 8.0;
  double rot = 0.0, torque = 0.0, lag = 0.0;
  int samples = 0;
  for (int j = 0; j < 3000; ++j) {
    rot += omega * m.spec.dt;
    step(m, s, w, DeviceInput{depth, rot});
    if (j >= 1500) {
      torque += s.report.torque_proximal;
      lag += rot - s.report.tip_rotation;
      ++samples;
    }
  }
  torque /= samples;
  lag /= samples;
  const double expected = mu * spec.instrument.radius * tension * theta;
  std::printf(
      "measured: friction torque %.4g N m, closed form mu r T theta %.4g N m; lag %.3f rad\n",
      torque, expected, lag);
  EXPECT_NEAR(torque, expected, 0.05 * expected);
  EXPECT_GT(lag, 0.0);
}

TEST(GradedNodes, LongWireCantileverWithin2PercentOn200Nodes) {
  // 1.5 m wire, 200 nodes: 1 mm over the distal 5 cm, coarser toward the hand; 37 mm free
  ModelSpec spec;
  spec.lumen = std::make_shared<test::FreeSpaceLumen>();
  spec.access = {Vec3::Zero(), Vec3::UnitX()};
  spec.instrument = instrument_preset("guidewire-035");
  spec.instrument.length = 1.5;
  spec.instrument.n_nodes = 200;
  spec.instrument.fine_spacing = 1e-3;
  spec.instrument.fine_length = 0.05;
  spec.forces.blood.viscosity = 0.0;
  spec.mass_damping = 60.0;
  const Model m = build_model(spec);
  EXPECT_LE(m.edge_len.back(), 1e-3 + 1e-12);
  const double q = 0.037;
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{q, 0.0}, 0.5);
  const double ei = m.bend_stiffness;
  const double expected = 0.005 * q;
  s.f_applied.back() = Vec3(0.0, expected * 3.0 * ei / (q * q * q), 0.0);
  hold(m, s, w, q, 0.0, 4000);
  const double deflection = std::abs(s.x.back().y());
  std::printf("measured: graded 1.5 m wire, 37 mm cantilever %+.2f %% (largest edge %.1f mm)\n",
              100.0 * (deflection - expected) / expected, m.edge_len.front() * 1e3);
  EXPECT_NEAR(deflection, expected, 0.02 * expected);
}

}  // namespace
}  // namespace af
