#include "angioforce/runtime/safety.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace af;

TEST(Safety, ClampsToTheDeclaredMaxima) {
  SafetyLimits l;
  l.max_force = 1.0;
  l.max_torque = 0.01;
  l.force_slew = 1e12;
  l.torque_slew = 1e12;
  SafetyFilter f(l);
  const auto flags = f.apply(3.0, -0.5, 1e-3, true);
  EXPECT_EQ(f.force(), 1.0);
  EXPECT_EQ(f.torque(), -0.01);
  EXPECT_TRUE(flags & kSafetyClamped);
  EXPECT_EQ(f.counters().clamped, 1u);
}

TEST(Safety, LimitsTheSlewRate) {
  SafetyLimits l;
  l.force_slew = 100.0;  // 0.1 N per 1 ms tick
  SafetyFilter f(l);
  f.apply(1.0, 0.0, 1e-3, true);
  EXPECT_NEAR(f.force(), 0.1, 1e-15);
  for (int i = 0; i < 20; ++i) f.apply(1.0, 0.0, 1e-3, true);
  EXPECT_EQ(f.force(), 1.0);  // reached, never overshoots
}

TEST(Safety, NonFiniteIsNeverPassedOn) {
  SafetyFilter f(SafetyLimits{5, 0.05, 1e12, 1e12, 0.005});
  f.apply(0.5, 0.0, 1e-3, true);
  const auto flags = f.apply(std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::infinity(), 1e-3, true);
  EXPECT_TRUE(flags & kSafetyNonFinite);
  EXPECT_EQ(f.force(), 0.0);
  EXPECT_EQ(f.torque(), 0.0);
  EXPECT_EQ(f.counters().non_finite, 1u);
}

TEST(Safety, InactiveRampsFromFullScaleToZeroInTheRampTime) {
  SafetyLimits l;
  l.max_force = 4.0;
  l.force_slew = 1e12;
  l.ramp_down_time = 0.005;
  SafetyFilter f(l);
  f.apply(4.0, 0.0, 1e-3, true);
  ASSERT_EQ(f.force(), 4.0);
  // 4 N at 4 N / 5 ms: 0.8 N per 1 ms tick, zero after 5 ticks
  for (int i = 0; i < 4; ++i) {
    f.apply(4.0, 0.0, 1e-3, false);
    EXPECT_GT(f.force(), 0.0);
  }
  EXPECT_NEAR(f.force(), 0.8, 1e-12);
  f.apply(4.0, 0.0, 1e-3, false);
  EXPECT_EQ(f.force(), 0.0);
}

TEST(Safety, CombinesWithTheDeviceMaxima) {
  SafetyLimits ours;
  ours.max_force = 5.0;
  ours.max_torque = 0.05;
  const SafetyLimits l = combine_limits(ours, 2.0, 0.0);  // 0: torque not declared
  EXPECT_EQ(l.max_force, 2.0);
  EXPECT_EQ(l.max_torque, 0.05);
}
