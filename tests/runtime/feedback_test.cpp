// The feedback modes of the haptic session: the default commands the hand force
// (af::calc_hand_force), `fused` and `proximal` command what they name, and the page's force
// warning fires on the force actually commanded, not on f_proximal.
#include <gtest/gtest.h>

#include <cmath>

#include "angioforce/runtime/session.hpp"
#include "angioforce/sim/simulate.hpp"
#include "session_util.hpp"

namespace af {
namespace {

struct LastTick {
  Snapshot snap;
  StepReport offline;  // the same step from an offline simulate
};

LastTick run(FeedbackForce feedback, double threshold) {
  const Trajectory traj = make_constant_speed(0.03, 1.5);
  SessionOptions o = aft::base_options();
  o.feedback = feedback;
  o.trajectory = traj;
  o.duration = 1.5;
  o.force_threshold = threshold;
  HapticSession s(o);
  s.start();
  EXPECT_TRUE(s.wait_for(30.0));
  LastTick out;
  EXPECT_TRUE(s.read_snapshot(out.snap));
  out.offline = simulate(aft::offline_model(), traj).back();
  return out;
}

TEST(Feedback, DefaultCommandsTheHandForce) {
  EXPECT_EQ(SessionOptions{}.feedback, FeedbackForce::kHand);
  const LastTick r = run(FeedbackForce::kHand, 0.5);
  ASSERT_GT(r.offline.contacts, 0) << "the push should reach the bend's wall";
  const Model m = aft::offline_model();
  EXPECT_EQ(r.snap.force_command,
            calc_hand_force(r.offline.f_proximal, r.offline.proximal_motion_parts, m.spec.fusion));
}

// With the paper's fused force commanded, a threshold between |f_proximal| and |f_fused| must
// raise the warning (the fused force is what the device pushes with), and with f_proximal
// commanded it must not; the warning follows |command| > threshold in both.
TEST(Feedback, WarningFiresOnTheCommandedForce) {
  const LastTick probe = run(FeedbackForce::kFused, 0.5);
  const double fused = std::abs(probe.offline.f_fused);
  const double prox = std::abs(probe.offline.f_proximal);
  ASSERT_GT(fused, 2.0 * prox) << "fused " << fused << " N, proximal " << prox << " N";
  const double thr = 0.5 * (fused + prox);

  const LastTick f = run(FeedbackForce::kFused, thr);
  EXPECT_EQ(f.snap.force_command, f.offline.f_fused);
  EXPECT_TRUE(f.snap.force_warning) << "command " << f.snap.force_command << " N, limit " << thr;

  const LastTick p = run(FeedbackForce::kProximal, thr);
  EXPECT_EQ(p.snap.force_command, p.offline.f_proximal);
  EXPECT_FALSE(p.snap.force_warning) << "command " << p.snap.force_command << " N, limit " << thr;
}

}  // namespace
}  // namespace af
