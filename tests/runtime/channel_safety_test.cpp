// ChannelSafety: every instrument channel clamped, slew-limited and NaN-guarded on its own, and
// all ramped to zero together when the link is lost (docs/runtime.md "Safety").
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "angioforce/runtime/safety.hpp"

using namespace af;

namespace {

using Arr = std::array<double, kMaxSafetyChannels>;
using Flags = std::array<std::uint8_t, kMaxSafetyChannels>;

SafetyLimits ours() {
  SafetyLimits l;
  l.max_force = 5.0;
  l.max_torque = 0.05;
  l.force_slew = 100.0;  // [N/s]: 0.1 N per 1 ms tick
  l.torque_slew = 1.0;
  l.ramp_down_time = 0.005;
  return l;
}

}  // namespace

TEST(ChannelSafety, EachChannelIsClampedToItsOwnDeclaredMaximum) {
  ChannelSafety s(ours());
  ASSERT_TRUE(s.bind(3, Arr{0.02, 1.0, 8.0}, Arr{1e-4, 0.01, 0.1}));
  EXPECT_EQ(s.channel(0).limits().max_force, 0.02);  // the device's, smaller than ours
  EXPECT_EQ(s.channel(1).limits().max_force, 1.0);
  EXPECT_EQ(s.channel(2).limits().max_force, 5.0);  // ours, smaller than the device's 8 N
  EXPECT_EQ(s.channel(2).limits().max_torque, 0.05);
  Flags fl{};
  // far above every limit, long enough for the slew to get there
  for (int i = 0; i < 1000; ++i) s.apply(Arr{50, 50, 50}, Arr{1, 1, 1}, 1e-3, true, fl);
  EXPECT_EQ(s.channel(0).force(), 0.02);
  EXPECT_EQ(s.channel(1).force(), 1.0);
  EXPECT_EQ(s.channel(2).force(), 5.0);
  EXPECT_EQ(s.channel(0).torque(), 1e-4);
  for (auto f : fl) EXPECT_TRUE(f & kSafetyClamped);
}

TEST(ChannelSafety, SlewAndNaNGuardActPerChannel) {
  ChannelSafety s(ours());
  s.bind(3, Arr{10, 10, 10}, Arr{1, 1, 1});
  Flags fl{};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // channel 0 steps to 1 N (slew-limited to 0.1 N in 1 ms), channel 1 gets NaN, channel 2 a
  // small change that the slew lets through
  const std::uint8_t any = s.apply(Arr{1.0, nan, 0.05}, Arr{0, 0, 0}, 1e-3, true, fl);
  EXPECT_DOUBLE_EQ(s.channel(0).force(), 0.1);
  EXPECT_EQ(fl[0], kSafetySlewLimited);
  EXPECT_EQ(s.channel(1).force(), 0.0);
  EXPECT_EQ(fl[1], kSafetyNonFinite);
  EXPECT_EQ(s.channel(2).force(), 0.05);
  EXPECT_EQ(fl[2], 0);
  EXPECT_EQ(any, kSafetySlewLimited | kSafetyNonFinite);
  EXPECT_EQ(s.channel(1).counters().non_finite, 1u);
  EXPECT_EQ(s.channel(0).counters().non_finite, 0u);
}

TEST(ChannelSafety, LinkLossRampsEveryChannelToZeroTogether) {
  ChannelSafety s(ours());
  s.bind(3, Arr{4, 2, 1}, Arr{0.04, 0.02, 0.01});
  Flags fl{};
  for (int i = 0; i < 1000; ++i) s.apply(Arr{4, -2, 1}, Arr{0.04, 0.02, -0.01}, 1e-3, true, fl);
  ASSERT_EQ(s.channel(1).force(), -2.0);
  // inactive: each channel from its full scale to zero within ramp_down_time (5 ms)
  for (int i = 0; i < 5; ++i) s.apply(Arr{4, -2, 1}, Arr{0.04, 0.02, -0.01}, 1e-3, false, fl);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(s.channel(c).force(), 0.0) << "channel " << c;
    EXPECT_EQ(s.channel(c).torque(), 0.0) << "channel " << c;
    EXPECT_EQ(fl[static_cast<std::size_t>(c)], kSafetyLinkLost);
  }
}

TEST(ChannelSafety, UnboundChannelsStayAtZeroAndAnInvalidDeviceValueCannotLoosenOurs) {
  ChannelSafety s(ours());
  s.bind(3, Arr{1, 1, 1}, Arr{0.01, 0.01, 0.01});
  Flags fl{};
  for (int i = 0; i < 100; ++i) s.apply(Arr{1, 1, 1}, Arr{0, 0, 0}, 1e-3, true, fl);
  // a new hello with one channel: the others go to zero at once and are no longer commanded
  s.bind(1, Arr{std::nan(""), 0, 0}, Arr{-1, 0, 0});
  EXPECT_EQ(s.channels(), 1);
  EXPECT_EQ(s.channel(0).limits().max_force, 5.0);  // a NaN device value leaves ours
  EXPECT_EQ(s.channel(0).limits().max_torque, 0.05);
  EXPECT_EQ(s.channel(1).force(), 0.0);
  EXPECT_EQ(s.channel(2).force(), 0.0);
  s.apply(Arr{1, 9, 9}, Arr{0, 9, 9}, 1e-3, true, fl);
  EXPECT_EQ(s.channel(1).force(), 0.0);
  EXPECT_EQ(fl[1], 0);
  // out-of-range channel counts are clamped to 1..3
  s.bind(7, Arr{1, 1, 1}, Arr{0.01, 0.01, 0.01});
  EXPECT_EQ(s.channels(), 3);
  s.bind(0, Arr{1, 1, 1}, Arr{0.01, 0.01, 0.01});
  EXPECT_EQ(s.channels(), 1);
}

TEST(ChannelSafety, InvalidOwnLimitsAreRefusedAtConstruction) {
  SafetyLimits l = ours();
  l.force_slew = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ChannelSafety{l}, std::invalid_argument);
}
