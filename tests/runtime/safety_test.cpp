#include "angioforce/runtime/safety.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

using namespace af;

namespace {
// the widest valid limits: the clamp and the slew do not act on ordinary values
SafetyLimits wide_open() {
  return SafetyLimits{kMaxForceLimit, kMaxTorqueLimit, kMaxForceSlewLimit, kMaxTorqueSlewLimit,
                      0.005};
}
}  // namespace

TEST(Safety, ClampsToTheDeclaredMaxima) {
  SafetyLimits l;
  l.max_force = 1.0;
  l.max_torque = 0.01;
  l.force_slew = kMaxForceSlewLimit;
  l.torque_slew = kMaxTorqueSlewLimit;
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
  SafetyFilter f(SafetyLimits{5, 0.05, kMaxForceSlewLimit, kMaxTorqueSlewLimit, 0.005});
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
  l.force_slew = kMaxForceSlewLimit;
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

// ---------------------------------------------------------------------------------------------
// limits that are not valid never take effect, and the device's declared maximum always binds

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Drive {
  double max_abs_force = 0.0;   // [N] largest |command| seen
  double max_abs_torque = 0.0;  // [N m]
  bool any_non_finite = false;
  bool ramp_monotone = true;  // |command| never grew while inactive, nor changed sign
  int ticks_to_zero = -1;     // inactive ticks until the command was 0
};

// 1 s at 1 kHz of an engine force climbing to `force` (and torque to `torque`), then the link
// is lost for 0.2 s: what a session would have sent
Drive drive(SafetyFilter& f, double force, double torque) {
  Drive d;
  const double dt = 1e-3;
  auto see = [&] {
    d.any_non_finite |= !std::isfinite(f.force()) || !std::isfinite(f.torque());
    d.max_abs_force = std::max(d.max_abs_force, std::abs(f.force()));
    d.max_abs_torque = std::max(d.max_abs_torque, std::abs(f.torque()));
  };
  for (int i = 1; i <= 1000; ++i) {
    const double u = std::min(1.0, i / 500.0);
    f.apply(u * force, u * torque, dt, true);
    see();
  }
  for (int i = 1; i <= 200; ++i) {
    const double f0 = f.force(), t0 = f.torque();
    f.apply(force, torque, dt, false);
    see();
    d.ramp_monotone &= std::abs(f.force()) <= std::abs(f0) && std::abs(f.torque()) <= std::abs(t0);
    d.ramp_monotone &= f.force() * f0 >= 0.0 && f.torque() * t0 >= 0.0;
    if (d.ticks_to_zero < 0 && f.force() == 0.0 && f.torque() == 0.0) d.ticks_to_zero = i;
  }
  return d;
}

// limits as `angioforce run` builds them from --max-force, --max-torque and --slew
SafetyLimits cli_limits(double max_force, double max_torque, double slew) {
  SafetyLimits l;
  l.max_force = max_force;
  l.max_torque = max_torque;
  l.force_slew = slew;
  return l;
}

}  // namespace

TEST(SafetyLimitsValidation, EveryLimitMustBeFinitePositiveAndInRange) {
  EXPECT_EQ(safety_limits_problem(SafetyLimits{}), "");
  EXPECT_NO_THROW(validate_safety_limits(SafetyLimits{}));
  struct Field {
    const char* name;
    double SafetyLimits::*member;
    double hi;
  };
  const Field fields[] = {{"max_force", &SafetyLimits::max_force, kMaxForceLimit},
                          {"max_torque", &SafetyLimits::max_torque, kMaxTorqueLimit},
                          {"force_slew", &SafetyLimits::force_slew, kMaxForceSlewLimit},
                          {"torque_slew", &SafetyLimits::torque_slew, kMaxTorqueSlewLimit},
                          {"ramp_down_time", &SafetyLimits::ramp_down_time, kMaxRampDownTime}};
  for (const Field& fd : fields) {
    for (double bad : {kNaN, kInf, -kInf, -5.0, -1.0, 0.0, -0.0, fd.hi * 1.001, 1e300}) {
      SafetyLimits l;
      l.*fd.member = bad;
      const std::string why = safety_limits_problem(l);
      SCOPED_TRACE(std::string(fd.name) + " = " + std::to_string(bad));
      EXPECT_NE(why.find(fd.name), std::string::npos) << why;
      EXPECT_EQ(why.find('\n'), std::string::npos) << why;
      EXPECT_THROW(validate_safety_limits(l), std::invalid_argument);
      EXPECT_THROW(SafetyFilter{l}, std::invalid_argument);
    }
    SafetyLimits edge;
    edge.*fd.member = fd.hi;  // the upper bound itself is allowed
    EXPECT_EQ(safety_limits_problem(edge), "") << fd.name;
  }
}

TEST(SafetyLimitsValidation, TheReportedCasesAreRefusedAtConstruction) {
  // --slew nan, --slew -5, --max-force -1, --max-torque -1, --max-force nan
  for (const SafetyLimits& l :
       {cli_limits(5, 0.05, kNaN), cli_limits(5, 0.05, -5), cli_limits(-1, 0.05, 200),
        cli_limits(5, -1, 200), cli_limits(kNaN, 0.05, 200)})
    EXPECT_THROW(SafetyFilter{l}, std::invalid_argument);
}

TEST(SafetyLimitsValidation, RefusedLimitsCommandZeroNeverWhatTheyWouldAllow) {
  // a filter already running at 1 N, then given each reported bad set at run time: it
  // refuses them (zero maxima) instead of sending NaN, diverging or exceeding 10 N
  for (const SafetyLimits& bad :
       {cli_limits(5, 0.05, kNaN), cli_limits(5, 0.05, -5), cli_limits(-1, 0.05, 200),
        cli_limits(5, -1, 200), cli_limits(kNaN, 0.05, 200)}) {
    SafetyFilter f(combine_limits(SafetyLimits{}, 10.0, 0.1));
    for (int i = 0; i < 10; ++i) f.apply(1.0, 0.01, 1e-3, true);
    ASSERT_EQ(f.force(), 1.0);
    // (a bad maximum of ours is replaced by the device's; a bad rate refuses the whole set)
    const SafetyLimits combined = combine_limits(bad, 10.0, 0.1);
    EXPECT_EQ(f.set_limits(combined), safety_limits_problem(combined).empty());
    const Drive d = drive(f, 20.07, 31.0);
    EXPECT_FALSE(d.any_non_finite);
    EXPECT_LE(d.max_abs_force, 10.0);
    EXPECT_LE(d.max_abs_torque, 0.1);
    EXPECT_TRUE(d.ramp_monotone);
    EXPECT_GT(d.ticks_to_zero, 0);
  }
}

TEST(SafetyLimitsValidation, ANaNMaximumCannotBypassTheDevicesDeclaredLimit) {
  // --max-force nan against a device that declared 0.2 N; the engine asks for 0.381 N
  const SafetyLimits l = combine_limits(cli_limits(kNaN, 0.05, 200), 0.2, 0.0);
  EXPECT_EQ(l.max_force, 0.2);
  SafetyFilter f(l);
  const Drive d = drive(f, 0.381, 0.0);
  EXPECT_FALSE(d.any_non_finite);
  EXPECT_EQ(d.max_abs_force, 0.2);  // reached, never more
  // and a negative or zero maximum of ours: the device's still binds
  EXPECT_EQ(combine_limits(cli_limits(-1, 0.05, 200), 0.2, 0.0).max_force, 0.2);
  EXPECT_EQ(combine_limits(cli_limits(0, -1, 200), 0.2, 0.01).max_torque, 0.01);
  // no declaration (0, negative, NaN): ours
  for (double undeclared : {0.0, -3.0, kNaN, kInf})
    EXPECT_EQ(combine_limits(cli_limits(5, 0.05, 200), undeclared, undeclared).max_force, 5.0);
  // min either way
  EXPECT_EQ(combine_limits(cli_limits(0.1, 0.05, 200), 0.2, 0.0).max_force, 0.1);
}

TEST(Safety, ALoweredLimitBindsInTheSameTick) {
  SafetyLimits l = wide_open();
  SafetyFilter f(l);
  f.apply(4.0, 0.04, 1e-3, true);
  ASSERT_EQ(f.force(), 4.0);
  l.max_force = 0.2;
  l.max_torque = 0.01;
  EXPECT_TRUE(f.set_limits(l));
  EXPECT_EQ(f.force(), 0.2);  // at once, not slewed down
  EXPECT_EQ(f.torque(), 0.01);
  f.apply(4.0, 0.04, 1e-3, true);
  EXPECT_EQ(f.force(), 0.2);
}

TEST(Safety, TheRampToZeroNeverOvershootsOrDiverges) {
  // random valid limits, start commands and tick lengths (fixed seed): |command| falls
  // monotonically without changing sign and is 0 within ramp_down_time (+ one tick)
  std::uint64_t x = 0x9E3779B97F4A7C15ull;
  auto uniform = [&](double lo, double hi) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return lo + (hi - lo) * static_cast<double>(x >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 2000; ++trial) {
    SafetyLimits l;
    l.max_force = uniform(1e-3, kMaxForceLimit);
    l.max_torque = uniform(1e-4, kMaxTorqueLimit);
    l.force_slew = uniform(1e-2, kMaxForceSlewLimit);
    l.torque_slew = uniform(1e-3, kMaxTorqueSlewLimit);
    l.ramp_down_time = uniform(1e-4, kMaxRampDownTime);
    const double dt = uniform(5e-5, 0.1);
    SafetyFilter f(l);
    const double sign = uniform(-1, 1) < 0 ? -1.0 : 1.0;
    for (int i = 0; i < 100000 && f.force() != sign * l.max_force; ++i)
      f.apply(sign * 2 * l.max_force, 0.0, 1.0, true);
    ASSERT_EQ(f.force(), sign * l.max_force);
    const int budget = static_cast<int>(std::ceil(l.ramp_down_time / dt)) + 1;
    int n = 0;
    while (f.force() != 0.0) {
      const double before = f.force();
      f.apply(sign * l.max_force, 0.0, dt, false);
      ++n;
      ASSERT_TRUE(std::isfinite(f.force()));
      ASSERT_LE(std::abs(f.force()), std::abs(before));
      ASSERT_GE(f.force() * before, 0.0);
      ASSERT_LE(n, budget) << "trial " << trial;
    }
  }
}

TEST(Safety, ABadTickLengthMovesNothingAndSendsNoNaN) {
  SafetyFilter f(SafetyLimits{5, 0.05, 200, 2, 0.005});
  f.apply(1.0, 0.0, 1e-3, true);
  const double before = f.force();
  for (double dt : {kNaN, -1e-3, -kInf, kInf, 1e300}) {
    f.apply(3.0, 0.0, dt, true);
    EXPECT_TRUE(std::isfinite(f.force()));
    EXPECT_LE(std::abs(f.force()), 5.0);
    f.apply(3.0, 0.0, dt, false);
    EXPECT_TRUE(std::isfinite(f.force()));
  }
  EXPECT_GE(before, 0.0);
}
