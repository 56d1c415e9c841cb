// What the hand feels (docs/physics.md "What the hand feels"): the default feedback equals the
// rod's proximal reaction at rest, resists the motion while pushing and pulling, and follows the
// calibrated component gains; the parts it scales add up to f_proximal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "angioforce/fusion/fusion.hpp"
#include "angioforce/io/scenario.hpp"
#include "angioforce/sim/model.hpp"
#include "angioforce/sim/simulate.hpp"

namespace af {
namespace {

FusionWeights with_gains(double g_collision, double g_friction) {
  FusionWeights w;  // the paper's weights, collision and friction used
  w.component_gains = {g_collision, g_friction, 1.0, 1.0};
  return w;
}

TEST(HandForce, GainsScaleOnlyTheMotionShare) {
  const std::array<double, kNumComponents> motion{0.010, 0.020, 0.0, 0.005};
  // gains 1: the reaction as simulated
  EXPECT_EQ(calc_hand_force(0.1, motion, with_gains(1.0, 1.0)), 0.1);
  // friction gain 2 adds one more friction motion share: 0.1 + 0.02 N
  EXPECT_NEAR(calc_hand_force(0.1, motion, with_gains(1.0, 2.0)), 0.12, 1e-15);
  // collision gain 0.5 removes half of its damping share: 0.1 - 0.005 N
  EXPECT_NEAR(calc_hand_force(0.1, motion, with_gains(0.5, 1.0)), 0.095, 1e-15);
  // a negative gain is clamped to 0 (never assists the motion), a huge one to kMaxHandGain
  EXPECT_NEAR(calc_hand_force(0.1, motion, with_gains(1.0, -3.0)), 0.08, 1e-15);
  EXPECT_NEAR(calc_hand_force(0.1, motion, with_gains(1.0, 1e9)), 0.1 + (kMaxHandGain - 1.0) * 0.02,
              1e-15);
  // the viscous component is unused in the paper's weights: its gain is ignored
  FusionWeights w = with_gains(1.0, 1.0);
  w.component_gains[3] = 3.0;
  EXPECT_EQ(calc_hand_force(0.1, motion, w), 0.1);
  // non-finite input never reaches the device
  EXPECT_EQ(calc_hand_force(std::nan(""), motion, w), 0.0);
  EXPECT_EQ(calc_hand_force(0.1, {std::nan(""), 0.0, 0.0, 0.0}, w), 0.1);
}

// push, hold still, pull back, hold still: t0 push end, t1 settle end, t2 pull end, t3 end
Trajectory push_hold_pull(double depth, double speed, double hold, double pull) {
  const double t0 = depth / speed;
  const double t1 = t0 + hold;
  const double t2 = t1 + pull / speed;
  const double t3 = t2 + hold;
  return Trajectory{{0.0, t0, t1, t2, t3},
                    {0.0, depth, depth, depth - pull, depth - pull},
                    {0.0, 0.0, 0.0, 0.0, 0.0}};
}

struct Phases {
  std::vector<StepReport> reports;
  std::size_t push_end = 0, rest_end = 0, pull_end = 0;
};

Phases run_phases(const std::string& scenario, std::vector<std::string> overrides,
                  const Trajectory& traj) {
  const Scenario sc = load_scenario(scenario, std::move(overrides));
  const Model m = build_model(sc.spec);
  Phases p;
  p.reports = simulate(m, traj);
  auto index_at = [&](double t) {
    return static_cast<std::size_t>(std::lround(t / m.spec.dt)) - 1;
  };
  p.push_end = index_at(traj.t[1]);
  p.rest_end = index_at(traj.t[2]);
  p.pull_end = index_at(traj.t[3]);
  return p;
}

// the parts are what f_proximal is made of: at rest the rest (inertia, mass damping) is gone, so
// the component parts sum to f_proximal (a check of the decomposition against the step's own
// momentum balance); and the motion shares are gone too
void expect_rest(const StepReport& r, const std::string& where) {
  double sum = 0.0, motion = 0.0;
  for (int i = 0; i < kNumComponents; ++i) {
    sum += r.proximal_parts[i];
    motion += std::abs(r.proximal_motion_parts[i]);
  }
  EXPECT_NEAR(sum, r.f_proximal, 1e-3) << where;
  // still creeping a little after 3 s (the 0.9 m wire settles slowly): under 2 mN in all
  EXPECT_LT(motion, 2e-3) << where;
  // with calibrated-looking gains far from 1 the command still equals f_proximal within 5 mN
  const double cmd = calc_hand_force(r.f_proximal, r.proximal_motion_parts, with_gains(1.5, 2.5));
  EXPECT_NEAR(cmd, r.f_proximal, 5e-3) << where;
  std::printf(
      "%s: f_proximal %.4f N, command %.4f N, parts sum %.4f N, |motion| %.2g N, "
      "f_fused %.4f N\n",
      where.c_str(), r.f_proximal, cmd, sum, motion, r.f_fused);
}

// A 0.035" guidewire pushed 0.5 m up into the aortic arch, then held still for 3 s: the command
// equals the physical reaction within 5 mN (the paper's fused force is not: a sum of magnitudes).
TEST(HandForce, AtRestInTheAorticArchEqualsTheProximalReaction) {
  const Phases p = run_phases("aortic-arch", {}, push_hold_pull(0.5, 0.05, 3.0, 0.05));
  const StepReport& rest = p.reports[p.rest_end];
  EXPECT_GT(rest.contacts, 0) << "the wire should lie against the wall";
  expect_rest(rest, "aortic-arch after 3 s still");
}

TEST(HandForce, AtRestInTheBendEqualsTheProximalReaction) {
  const Phases p = run_phases("bend", {}, push_hold_pull(0.08, 0.005, 3.0, 0.02));
  const StepReport& rest = p.reports[p.rest_end];
  EXPECT_GT(rest.contacts, 0) << "the catheter should press on the bend's wall";
  expect_rest(rest, "bend after 3 s still");
}

// While pushing, the command resists insertion (> 0) and more than at rest; while pulling, it
// resists the pull: below the rest force, and negative (the hand is pulled into the body).
// Raising the friction gain raises the push force and lowers the pull force by the friction
// motion share times the gain change, and leaves the rest force alone.
TEST(HandForce, ResistsTheMotionAndFollowsTheGains) {
  const Phases p = run_phases("bend", {}, push_hold_pull(0.08, 0.005, 3.0, 0.02));
  const StepReport& push = p.reports[p.push_end - 100];
  const StepReport& rest = p.reports[p.rest_end];
  const StepReport& pull = p.reports[p.pull_end - 100];
  ASSERT_GT(push.contacts, 0);
  ASSERT_GT(pull.contacts, 0);
  const FusionWeights g1 = with_gains(1.0, 1.0), g2 = with_gains(1.0, 2.0);
  auto cmd = [](const StepReport& r, const FusionWeights& w) {
    return calc_hand_force(r.f_proximal, r.proximal_motion_parts, w);
  };
  EXPECT_GT(cmd(push, g1), 0.0);
  EXPECT_GT(cmd(push, g1), cmd(rest, g1));
  EXPECT_LT(cmd(pull, g1), cmd(rest, g1));
  EXPECT_LT(cmd(pull, g1), 0.0);
  // friction's motion share resists: > 0 pushing, < 0 pulling
  EXPECT_GT(push.proximal_motion_parts[1], 0.0);
  EXPECT_LT(pull.proximal_motion_parts[1], 0.0);
  EXPECT_NEAR(cmd(push, g2) - cmd(push, g1), push.proximal_motion_parts[1], 1e-12);
  EXPECT_NEAR(cmd(pull, g2) - cmd(pull, g1), pull.proximal_motion_parts[1], 1e-12);
  EXPECT_NEAR(cmd(rest, g2), cmd(rest, g1), 1e-3);
}

}  // namespace
}  // namespace af
