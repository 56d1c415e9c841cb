// A version 2 device with three instrument channels driving a session: today's single-instrument
// engine drives channel 0 (its forces equal an offline af::simulate bit for bit), the other
// channels are commanded zero, every channel within its own declared limit, and the watchdog
// zeroes them all (docs/runtime.md "Channels").
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>

#include <cmath>

#include "angioforce/device/emulator.hpp"
#include "angioforce/device/link.hpp"
#include "angioforce/runtime/recording.hpp"
#include "angioforce/runtime/session.hpp"
#include "session_util.hpp"

using namespace af;

namespace {

struct ChannelRun {
  std::unique_ptr<DeviceEmulator> emu;
  LinkStats link;
  bool ok = false;
};

ChannelRun run_v2(EmulatorOptions eo, double watchdog, const SafetyLimits& safety) {
  std::string slave;
  auto master = open_pty_master(slave);
  ChannelRun r;
  r.emu = std::make_unique<DeviceEmulator>(std::move(master), std::move(eo));
  SessionOptions o = aft::base_options();
  o.safety = safety;
  o.device = "serial:" + slave;
  o.realtime = true;
  o.watchdog = watchdog;
  HapticSession s(o);
  s.start();
  sched_param sp{};
  sp.sched_priority = 70;
  const bool rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  r.ok = r.emu->run();
  if (rt) {
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  }
  s.stop();
  s.wait();
  r.link = s.link_stats();
  return r;
}

}  // namespace

TEST(DeviceChannels, ChannelZeroEqualsSimulateAndTheOtherChannelsAreCommandedZero) {
  EmulatorOptions eo;
  eo.version = 2;
  eo.channels = 3;
  eo.trajectory = make_constant_speed(0.03, 1.5);  // (fast enough to touch the wall)
  eo.channel_trajectories = {make_constant_speed(0.02, 1.5), make_constant_speed(0.005, 1.5)};
  const ChannelRun r = run_v2(eo, 0.5, aft::wide_limits());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.link.version, proto::kVersion2);
  EXPECT_EQ(r.link.channels, 3);
  EXPECT_EQ(r.link.frames_dropped(), 0u);
  const auto ref = simulate(aft::offline_model(), eo.trajectory);
  EXPECT_EQ(r.link.motion_accepted, ref.size());
  std::vector<const ForceLogEntry*> answers;
  for (const auto& e : r.emu->force_log()) {
    ASSERT_EQ(e.version, proto::kVersion2);
    ASSERT_EQ(e.n_channels, 3);
    for (int c = 1; c < 3; ++c) {
      ASSERT_EQ(e.channel[static_cast<std::size_t>(c)].force, 0.0);
      ASSERT_EQ(e.channel[static_cast<std::size_t>(c)].torque, 0.0);
    }
    if (e.sample_index >= 0 && (e.flags & proto::kForceLinkLost) == 0) answers.push_back(&e);
  }
  ASSERT_GE(answers.size(), ref.size());
  bool any = false;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    ASSERT_EQ(answers[i]->sample_index, static_cast<std::int64_t>(i));
    ASSERT_EQ(answers[i]->force, ref[i].f_fused) << "sample " << i;
    ASSERT_EQ(answers[i]->torque, ref[i].torque_proximal) << "sample " << i;
    any |= ref[i].f_fused != 0.0;
  }
  EXPECT_TRUE(any);
}

TEST(DeviceChannels, EachChannelsDeclaredLimitBindsAndTheWatchdogZeroesEveryChannel) {
  EmulatorOptions eo;
  eo.version = 2;
  eo.channels = 2;
  eo.channel_caps[0].max_force = 0.02;  // far below the engine's force: the clamp must act
  eo.channel_caps[0].max_torque = 1e-4;
  eo.channel_caps[1].max_force = 0.5;
  eo.trajectory = make_constant_speed(0.03, 2.0);
  eo.faults = parse_faults("stop@1.2,resume@1.5");
  const ChannelRun r = run_v2(eo, 0.050, aft::wide_limits());
  ASSERT_TRUE(r.ok);
  EXPECT_GE(r.link.watchdog_trips, 1u);
  EXPECT_EQ(r.link.handshakes, 2u);
  bool clamped = false, lost = false;
  double largest = 0.0;
  for (const auto& e : r.emu->force_log()) {
    ASSERT_EQ(e.n_channels, 2);
    for (int c = 0; c < 2; ++c) {
      const auto& k = e.channel[static_cast<std::size_t>(c)];
      ASSERT_TRUE(std::isfinite(k.force) && std::isfinite(k.torque));
      ASSERT_LE(std::abs(k.force), eo.channel_caps[static_cast<std::size_t>(c)].max_force);
      ASSERT_LE(std::abs(k.torque), eo.channel_caps[static_cast<std::size_t>(c)].max_torque);
    }
    clamped |= (e.channel[0].flags & proto::kForceClamped) != 0;
    if (e.channel[0].flags & proto::kForceLinkLost) {
      lost = true;
      EXPECT_TRUE(e.channel[1].flags & proto::kForceLinkLost);  // one watchdog, every channel
    }
    largest = std::max(largest, std::abs(e.force));
  }
  EXPECT_TRUE(clamped);
  EXPECT_TRUE(lost);
  EXPECT_EQ(largest, 0.02);
  EXPECT_EQ(r.emu->force_log().back().channel[0].force, 0.0);
  EXPECT_EQ(r.emu->force_log().back().channel[1].force, 0.0);
}

TEST(DeviceChannels, AVersionTwoDeviceThatSendsTheWrongChannelCountIsDroppedNotFollowed) {
  EmulatorOptions eo;
  eo.version = 2;
  eo.channels = 2;
  eo.trajectory = make_constant_speed(0.01, 1.0);
  eo.faults = parse_faults("channels@0.3:5");
  const ChannelRun r = run_v2(eo, 0.5, aft::wide_limits());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.link.bad_channels, 5u);
  EXPECT_EQ(r.link.motion_accepted, r.emu->stats().samples_sent);
  EXPECT_EQ(r.link.handshakes, 1u);
  ASSERT_NE(r.link.last_reject, nullptr);
  EXPECT_STREQ(r.link.last_reject, "motion v2: channel count differs from the hello's");
}
