// Closed-form rod mechanics: cantilever deflection and Euler buckling of the discrete rod.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "angioforce/sim/model.hpp"
#include "test_lumens.hpp"

namespace af {
namespace {

// a steel-like wire, 1 mm spacing; insertion 0.1 m puts a node exactly on the clamp
constexpr double kFreeLength = 0.1;  // [m]
constexpr double kSpacing = 1e-3;    // [m]

Model free_rod(double mass_damping) {
  ModelSpec spec;
  spec.lumen = std::make_shared<test::FreeSpaceLumen>();
  spec.access = {Vec3::Zero(), Vec3::UnitX()};
  spec.instrument.name = "test-wire";
  spec.instrument.radius = 0.5e-3;
  spec.instrument.young_modulus = 1.0e9;
  spec.instrument.density = 7800.0;
  spec.instrument.n_nodes = 106;
  spec.instrument.length = 105 * kSpacing;
  spec.mass_damping = mass_damping;
  spec.forces.blood.viscosity = 0.0;
  return build_model(spec);
}

// run `steps` steps holding the insertion at kFreeLength
void hold(const Model& m, State& s, Workspace& w, int steps) {
  for (int j = 0; j < steps; ++j) step(m, s, w, DeviceInput{kFreeLength, 0.0});
}

TEST(Cantilever, TipDeflectionMatchesFL3Over3EI) {
  const Model m = free_rod(60.0);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{kFreeLength, 0.0}, 1.0);
  const double ei = m.bend_stiffness;
  // small transverse tip load: deflection 0.5 % of the length
  const double expected = 0.005 * kFreeLength;
  const double f = expected * 3.0 * ei / std::pow(kFreeLength, 3);
  s.f_applied.back() = Vec3(0.0, f, 0.0);
  hold(m, s, w, 4000);
  const double deflection = s.x.back().y();
  std::printf("measured: cantilever, 100 segments, %+.3f %%\n",
              100.0 * (deflection - expected) / expected);
  EXPECT_NEAR(deflection, expected, 0.02 * expected)
      << "relative error " << (deflection - expected) / expected << ", "
      << "F = " << f << " N, EI = " << ei << " N m^2";
  // and it has settled: the proximal reaction carries the load (shear at the clamp = F)
  EXPECT_LT(s.v.back().norm(), 1e-6);
}

// lateral tip deflection after a small kick under an axial compressive tip load
double buckling_response(double load_fraction) {
  const Model m = free_rod(20.0);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{kFreeLength, 0.0}, 1.0);
  const double p_cr = kPi * kPi * m.bend_stiffness / (4.0 * kFreeLength * kFreeLength);
  const double p = load_fraction * p_cr;
  // a short lateral kick, then the pure axial dead load toward the clamp
  s.f_applied.back() = Vec3(-p, 1e-3 * p, 0.0);
  hold(m, s, w, 100);
  s.f_applied.back() = Vec3(-p, 0.0, 0.0);
  hold(m, s, w, 8000);
  return std::abs(s.x.back().y());
}

TEST(EulerBuckling, StaysStraightBelowCriticalLoad) {
  // clamped-free critical load pi^2 EI / (4 L^2); 5 % below it the kick decays
  EXPECT_LT(buckling_response(0.95), 1e-4 * kFreeLength);
}

TEST(EulerBuckling, BucklesAboveCriticalLoad) {
  // 5 % above it the kick grows into a buckled shape
  EXPECT_GT(buckling_response(1.05), 0.05 * kFreeLength);
}

TEST(Rod, InputOutOfRangeIsRejectedAndKept) {
  const Model m = free_rod(20.0);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  step(m, s, w, DeviceInput{0.01, 0.0});
  step(m, s, w, DeviceInput{std::nan(""), 0.0});
  EXPECT_TRUE(s.report.events & kEventInputRejected);
  EXPECT_DOUBLE_EQ(s.report.insertion, 0.01);
  step(m, s, w, DeviceInput{1.0, 0.0});  // longer than the instrument
  EXPECT_TRUE(s.report.events & kEventInputRejected);
}

TEST(Rod, NonFiniteStateNeverReachesTheReport) {
  const Model m = free_rod(20.0);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{0.05, 0.0}, 0.2);
  s.f_applied.back() = Vec3(std::nan(""), 0.0, 0.0);
  step(m, s, w, DeviceInput{0.05, 0.0});
  EXPECT_TRUE(s.report.events & kEventNonFinite);
  EXPECT_EQ(s.report.f_proximal, 0.0);
  EXPECT_EQ(s.report.f_fused, 0.0);
  EXPECT_EQ(s.n_faults, 1u);
  s.f_applied.back().setZero();
  step(m, s, w, DeviceInput{0.05, 0.0});
  EXPECT_FALSE(s.report.events & kEventNonFinite);
  EXPECT_TRUE(std::isfinite(s.x.back().x()));
}

TEST(Rod, TorsionTransmitsRotationToTheTip) {
  const Model m = free_rod(20.0);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  feed_to(m, s, w, DeviceInput{kFreeLength, 0.0}, 0.5);
  feed_to(m, s, w, DeviceInput{kFreeLength, 1.0}, 1.0);
  hold(m, s, w, 0);
  for (int j = 0; j < 1000; ++j) step(m, s, w, DeviceInput{kFreeLength, 1.0});
  // free space, no friction: the whole rod follows the proximal rotation
  EXPECT_NEAR(s.twist.back(), 1.0, 1e-6);
  EXPECT_NEAR(s.report.torque_proximal, 0.0, 1e-9);
}

}  // namespace
}  // namespace af
