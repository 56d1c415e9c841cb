#include "angioforce/forces/forces.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "angioforce/math.hpp"

namespace af {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(WallStiffness, PaperCatheterIs72PiNewtonPerMetre) {
  // eq. (2): K = E S / X = 5 kPa * 0.0576 pi cm^2 / 0.4 mm = 5e3 * 5.76e-6 pi / 4e-4
  //        = 72 pi N/m = 226.195 N/m
  const double k = calc_wall_stiffness(5.0e3, 0.0576 * kPi * 1e-4, 0.4e-3);
  EXPECT_NEAR(k, 226.1947, 1e-4);
}

TEST(WallStiffness, PaperGuidewireIs12Point5PiNewtonPerMetre) {
  // 5e3 * 0.01 pi cm^2 / 0.4 mm = 12.5 pi = 39.2699 N/m
  EXPECT_NEAR(calc_wall_stiffness(5.0e3, 0.01 * kPi * 1e-4, 0.4e-3), 39.2699, 1e-4);
}

TEST(WallStiffness, NonsenseGivesZero) {
  EXPECT_EQ(calc_wall_stiffness(5e3, 1e-5, 0.0), 0.0);
  EXPECT_EQ(calc_wall_stiffness(-5e3, 1e-5, 4e-4), 0.0);
  EXPECT_EQ(calc_wall_stiffness(kNaN, 1e-5, 4e-4), 0.0);
  EXPECT_EQ(calc_wall_stiffness(5e3, kInf, 4e-4), 0.0);
}

TEST(CollisionForce, SpringDamperOfEq1) {
  const double k = 72.0 * kPi;
  // at the paper's cap dX = 3 mm, no rate: F = 226.195 * 0.003 = 0.678584 N
  EXPECT_NEAR(calc_collision_force(3e-3, 0.0, k, 0.0), 0.678584, 1e-6);
  // with damping D = 0.5 N s/m and rate 0.01 m/s: + 0.005 N
  EXPECT_NEAR(calc_collision_force(3e-3, 0.01, k, 0.5), 0.683584, 1e-6);
}

TEST(CollisionForce, NoContactNoPullAndNonFiniteGiveZero) {
  EXPECT_EQ(calc_collision_force(0.0, 1.0, 200.0, 1.0), 0.0);
  EXPECT_EQ(calc_collision_force(-1e-3, 0.0, 200.0, 1.0), 0.0);
  // the wall recedes faster than the spring pushes: clamped to 0, never pulls
  EXPECT_EQ(calc_collision_force(1e-3, -1.0, 200.0, 1.0), 0.0);
  EXPECT_EQ(calc_collision_force(kNaN, 0.0, 200.0, 1.0), 0.0);
  EXPECT_EQ(calc_collision_force(1e-3, kInf, 200.0, 1.0), 0.0);
}

TEST(FrictionForce, SlidingFastIsCoulombMuFc) {
  // s >> v0: mu F_c (1 - v0^2 / (2 s^2)) = 0.2 within 1e-8
  EXPECT_NEAR(calc_friction_force(0.1, 2.0, 1.0, 1e-4), 0.2, 1e-8);
  EXPECT_NEAR(calc_friction_force(0.1, 2.0, -1.0, 1e-4), 0.2, 1e-8);
}

TEST(FrictionForce, AtStickVelocityIsCoulombOverSqrt2) {
  EXPECT_NEAR(calc_friction_force(0.1, 2.0, 1e-4, 1e-4), 0.2 / std::sqrt(2.0), 1e-12);
}

TEST(FrictionForce, RegularizedLinearBelowStickVelocity) {
  // s << v0: slope mu F_c / v0 = 0.2 / 1e-4 = 2000 N/(m/s), within 1e-6 relative at s = v0/1000
  const double s = 1e-7;
  EXPECT_NEAR(calc_friction_force(0.1, 2.0, s, 1e-4), 2000.0 * s, 2000.0 * s * 1e-6);
  EXPECT_EQ(calc_friction_force(0.1, 2.0, 0.0, 1e-4), 0.0);
}

TEST(FrictionForce, CappedByCoulombAndMonotoneInSpeed) {
  double prev = 0.0;
  for (int i = 0; i <= 200; ++i) {
    const double s = 1e-7 * std::pow(1.1, i);
    const double f = calc_friction_force(0.25, 3.0, s, 1e-4);
    EXPECT_LE(f, 0.75) << s;
    EXPECT_GE(f, prev) << s;
    prev = f;
  }
  EXPECT_NEAR(prev, 0.75, 1e-9);
}

TEST(FrictionForce, ZeroStickVelocityIsPlainCoulomb) {
  EXPECT_DOUBLE_EQ(calc_friction_force(0.1, 2.0, 1e-9, 0.0), 0.2);
}

TEST(FrictionForce, NonsenseGivesZero) {
  EXPECT_EQ(calc_friction_force(0.1, -2.0, 1.0, 1e-4), 0.0);
  EXPECT_EQ(calc_friction_force(-0.1, 2.0, 1.0, 1e-4), 0.0);
  EXPECT_EQ(calc_friction_force(0.1, kNaN, 1.0, 1e-4), 0.0);
  EXPECT_EQ(calc_friction_force(0.1, 2.0, kInf, 1e-4), 0.0);
}

TEST(Poiseuille, ResistanceMatchesEq7And8) {
  // eta = 4.16 mPa s, l = 1 cm, R = 2 mm: 8 * 4.16e-3 * 0.01 / (pi * 1.6e-11)
  //     = 6.620846e6 Pa s/m^3 (hand-computed)
  const double rb = calc_poiseuille_resistance(4.16e-3, 0.01, 2e-3);
  EXPECT_NEAR(rb, 6.620846e6, 1.0);
  // eq. (7): Q = pi R^4 dP / (8 eta l) with dP = R_B Q (eq. 8) returns the same Q
  const double q = 1e-6;
  const double dp = rb * q;
  EXPECT_NEAR(kPi * std::pow(2e-3, 4) * dp / (8.0 * 4.16e-3 * 0.01), q, 1e-15);
}

TEST(Poiseuille, ResistanceScalesAsLengthOverR4) {
  const double a = calc_poiseuille_resistance(4.16e-3, 0.01, 2e-3);
  EXPECT_NEAR(calc_poiseuille_resistance(4.16e-3, 0.02, 2e-3) / a, 2.0, 1e-12);
  EXPECT_NEAR(calc_poiseuille_resistance(4.16e-3, 0.01, 4e-3) / a, 1.0 / 16.0, 1e-12);
  EXPECT_EQ(calc_poiseuille_resistance(4.16e-3, 0.01, 0.0), 0.0);
  EXPECT_EQ(calc_poiseuille_resistance(kNaN, 0.01, 2e-3), 0.0);
  EXPECT_EQ(calc_poiseuille_resistance(4.16e-3, -0.01, 2e-3), 0.0);
}

TEST(BloodForce, AorticFlowOnOneCentimetreOfGuidewire) {
  // Q = 5 L/min = 8.3333e-5 m^3/s, R = 12.5 mm, l = 1 cm, S = pi (1 mm)^2:
  // R_B = 8 * 4.16e-3 * 0.01 / (pi 12.5e-3^4) = 4339.037 Pa s/m^3, dP = 0.361586 Pa,
  // F_b = dP S = 1.135957e-6 N
  const double q = 5e-3 / 60.0;
  const double f = calc_blood_force(4.16e-3, 0.01, 12.5e-3, q, kPi * 1e-6);
  EXPECT_NEAR(f, 1.135957e-6, 1e-12);
  // signed like Q
  EXPECT_NEAR(calc_blood_force(4.16e-3, 0.01, 12.5e-3, -q, kPi * 1e-6), -f, 1e-18);
  EXPECT_EQ(calc_blood_force(4.16e-3, 0.01, 12.5e-3, q, -1.0), 0.0);
  EXPECT_EQ(calc_blood_force(4.16e-3, 0.01, 12.5e-3, kNaN, 1e-6), 0.0);
}

TEST(BloodForce, StraightTubeClosedForm8EtaQr2LOverR4) {
  // summed over segments, F_b = 8 eta Q r^2 L / R^4 (S = pi r^2); L = 0.2 m in 100 segments
  const double eta = 4.16e-3, q = 1e-6, r = 0.5e-3, big_r = 3e-3, len = 0.2;
  double sum = 0.0;
  for (int i = 0; i < 100; ++i) sum += calc_blood_force(eta, len / 100, big_r, q, kPi * r * r);
  EXPECT_NEAR(sum, 8.0 * eta * q * r * r * len / std::pow(big_r, 4), 1e-15);
}

TEST(MeanBloodVelocity, AnnulusFlow) {
  // Q = 1 mL/s, R = 2 mm, r = 1 mm: 1e-6 / (pi (4e-6 - 1e-6)) = 0.1061033 m/s
  EXPECT_NEAR(calc_mean_blood_velocity(1e-6, 2e-3, 1e-3), 0.1061033, 1e-7);
  EXPECT_NEAR(calc_mean_blood_velocity(-1e-6, 2e-3, 1e-3), -0.1061033, 1e-7);
  // instrument fills the lumen (r >= R): no annulus, 0 by definition
  EXPECT_EQ(calc_mean_blood_velocity(1e-6, 2e-3, 2e-3), 0.0);
  EXPECT_EQ(calc_mean_blood_velocity(1e-6, 2e-3, 3e-3), 0.0);
  EXPECT_EQ(calc_mean_blood_velocity(1e-6, kNaN, 1e-3), 0.0);
}

TEST(ViscousForce, StokesEq11) {
  // 6 pi * 4.16e-3 Pa s * 0.05 m/s * 0.01 m = 3.920708e-5 N
  EXPECT_NEAR(calc_viscous_force(6.0 * kPi, 4.16e-3, 0.05, 0.01), 3.920708e-5, 1e-11);
  EXPECT_NEAR(calc_viscous_force(6.0 * kPi, 4.16e-3, -0.05, 0.01), -3.920708e-5, 1e-11);
  EXPECT_EQ(calc_viscous_force(6.0 * kPi, 4.16e-3, 0.05, -0.01), 0.0);
  EXPECT_EQ(calc_viscous_force(6.0 * kPi, kInf, 0.05, 0.01), 0.0);
}

TEST(ForceParams, DefaultsAreThePapers) {
  const ForceParams p;
  EXPECT_DOUBLE_EQ(p.collision.wall_modulus, 5.0e3);
  EXPECT_DOUBLE_EQ(p.collision.max_deformation, 3.0e-3);
  EXPECT_DOUBLE_EQ(p.blood.viscosity, 4.16e-3);
  EXPECT_NEAR(p.viscous.stokes_k, 6.0 * kPi, 1e-12);
  EXPECT_DOUBLE_EQ(p.friction.mu, 0.1);
}

}  // namespace
}  // namespace af
