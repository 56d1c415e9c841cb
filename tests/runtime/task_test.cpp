// TaskTracker (docs/training-view.md "Session metrics"): success after the hold, time-out,
// milestones on the path, wall-force exceedances, buckling and prolapse, the hand's path, on
// scripted samples whose expected values follow from the script by hand.
#include "angioforce/runtime/task.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace af {
namespace {

constexpr double kDt = 1e-3;  // [s]

// a (root, along x, 0.1 m), b (from a at 0.06 m, along y, 0.05 m), c (from a's end, 0.08 m)
CenterlineTree make_tree() {
  CenterlineTree t;
  Branch a;
  a.name = "a";
  a.points = {Vec3(0, 0, 0), Vec3(0.1, 0, 0)};
  a.radius = {0.004, 0.004};
  a.wall_thickness = {4e-4, 4e-4};
  Branch b = a;
  b.name = "b";
  b.points = {Vec3(0.06, 0, 0), Vec3(0.06, 0.05, 0)};
  b.parent_index = 0;
  b.parent_arc_length = 0.06;
  Branch c = a;
  c.name = "c";
  c.points = {Vec3(0.1, 0, 0), Vec3(0.18, 0, 0)};
  c.parent_index = 0;
  c.parent_arc_length = 0.1;
  t.branches = {a, b, c};
  return t;
}

TaskSpec make_task(int branch, double depth, double tol, double time_allowed) {
  TaskSpec s;
  s.target_branch = branch == 1 ? "b" : "c";
  s.target_branch_index = branch;
  s.target_depth = depth;
  s.tolerance = tol;
  s.time_allowed = time_allowed;
  s.wall_force_limit = 0.5;
  s.hold_time = 1.0;
  return s;
}

// one step of a tip on (branch, arc), hand at `ins`
TaskSample at(int branch, double arc, double ins) {
  TaskSample s;
  s.dt = kDt;
  s.insertion = ins;
  s.tip_branch = branch;
  s.tip_arc_length = arc;
  return s;
}

// the tip on a at 20 mm/s to 0.06 m (3 s), then into b at 20 mm/s up to `stop` and held there
void push_into_b(TaskTracker& tr, double stop, int steps) {
  const double v = 0.02;  // [m/s]
  for (int i = 1; i <= steps; ++i) {
    const double s = std::min(v * i * kDt, 0.06 + stop);  // [m] depth from the root
    tr.update(s <= 0.06 ? at(0, s, s) : at(1, s - 0.06, s));
  }
}

TEST(Task, DepthsFollowTheTree) {
  const TaskTracker tr(make_task(2, 0.03, 0.01, 10), make_tree(), 0.5);
  EXPECT_DOUBLE_EQ(tr.calc_depth(0, 0.05), 0.05);
  EXPECT_DOUBLE_EQ(tr.calc_depth(1, 0.01), 0.07);
  EXPECT_DOUBLE_EQ(tr.calc_depth(2, 0.01), 0.11);
  EXPECT_TRUE(std::isnan(tr.calc_depth(-1, 0.0)));
  // milestones: the target's path from the root, a then c (b is not on it)
  const TaskMetrics& m = tr.metrics();
  ASSERT_EQ(m.n_milestones, 2);
  EXPECT_EQ(std::string(m.milestones[0].name.data()), "a");
  EXPECT_EQ(std::string(m.milestones[1].name.data()), "c");
  EXPECT_EQ(m.state, TaskState::kInProgress);
}

TEST(Task, SucceedsAfterHoldingTheTipInTheTarget) {
  // target b at 30 +- 5.25 mm: the tip enters the zone at 24.75 mm into b, 84.75 mm from the
  // root, in the step ending at 4.238 s at 20 mm/s (84.76 mm); it stops at 30 mm and stays:
  // success when 1 s in the zone has added up, in the step ending at 5.237 s
  const TaskSpec task = make_task(1, 0.03, 0.00525, 60);
  TaskTracker tr(task, make_tree(), 0.5);
  push_into_b(tr, 0.03, 4237);
  EXPECT_EQ(tr.metrics().state, TaskState::kInProgress);
  EXPECT_NEAR(tr.metrics().distance_to_target, 1e-5, 1e-9);  // 84.74 mm: 0.01 mm short
  TaskTracker t2(task, make_tree(), 0.5);
  push_into_b(t2, 0.03, 4238);
  EXPECT_EQ(t2.metrics().state, TaskState::kInTarget);
  EXPECT_EQ(t2.metrics().distance_to_target, 0.0);
  TaskTracker t3(task, make_tree(), 0.5);
  push_into_b(t3, 0.03, 5236);
  EXPECT_EQ(t3.metrics().state, TaskState::kInTarget);
  EXPECT_NEAR(t3.metrics().time_in_target, 0.999, 1e-9);
  t3.update(at(1, 0.03, 0.09));
  const TaskMetrics& m = t3.metrics();
  EXPECT_EQ(m.state, TaskState::kSucceeded);
  EXPECT_NEAR(m.completed_at, 5.237, 1e-9);
  EXPECT_NEAR(m.time_to_target, 4.237, 1e-9);  // the start of the step that entered
  // milestones: a at the first step, b when the depth passed 60 mm (3.000 s, +1 step)
  ASSERT_EQ(m.n_milestones, 2);
  EXPECT_NEAR(m.milestones[0].time, 0.001, 1e-12);
  EXPECT_NEAR(m.milestones[1].time, 3.0005, 0.0006);
  // final: leaving the target later changes nothing
  for (int i = 0; i < 100; ++i) t3.update(at(0, 0.01, 0.01));
  EXPECT_EQ(t3.metrics().state, TaskState::kSucceeded);
  EXPECT_NEAR(t3.metrics().completed_at, 5.237, 1e-9);
}

TEST(Task, LeavingTheTargetRestartsTheHold) {
  TaskTracker tr(make_task(1, 0.03, 0.005, 60), make_tree(), 0.5);
  for (int i = 0; i < 600; ++i) tr.update(at(1, 0.03, 0.09));  // 0.6 s in
  EXPECT_NEAR(tr.metrics().time_in_target, 0.6, 1e-9);
  for (int i = 0; i < 10; ++i) tr.update(at(1, 0.04, 0.1));  // 40 mm: out of 30 +- 5
  EXPECT_EQ(tr.metrics().state, TaskState::kInProgress);
  EXPECT_EQ(tr.metrics().time_in_target, 0.0);
  EXPECT_NEAR(tr.metrics().distance_to_target, 0.005, 1e-12);
  for (int i = 0; i < 1000; ++i) tr.update(at(1, 0.03, 0.09));
  EXPECT_EQ(tr.metrics().state, TaskState::kSucceeded);
  EXPECT_NEAR(tr.metrics().completed_at, 1.61, 1e-9);
  EXPECT_NEAR(tr.metrics().time_to_target, 0.61, 1e-9);
}

TEST(Task, TimesOutWhenTheTimeAllowedPasses) {
  TaskTracker tr(make_task(2, 0.03, 0.005, 2.0), make_tree(), 0.5);
  for (int i = 0; i < 1999; ++i) tr.update(at(1, 0.01, 0.07));  // in b, not on c's path
  EXPECT_EQ(tr.metrics().state, TaskState::kInProgress);
  tr.update(at(1, 0.01, 0.07));
  EXPECT_EQ(tr.metrics().state, TaskState::kTimedOut);
  // b is not a milestone of c; a was never visited
  EXPECT_TRUE(std::isnan(tr.metrics().milestones[0].time));
  // reaching the target after the time-out does not succeed
  for (int i = 0; i < 2000; ++i) tr.update(at(2, 0.03, 0.13));
  EXPECT_EQ(tr.metrics().state, TaskState::kTimedOut);
  EXPECT_TRUE(std::isnan(tr.metrics().time_to_target));
}

TEST(Task, CountsWallForceExceedancesWithWhereAndHowLong) {
  TaskTracker tr(std::nullopt, make_tree(), 0.5);
  EXPECT_EQ(tr.metrics().state, TaskState::kNone);
  auto run = [&](int steps, double f, Vec3 p, int branch, double arc) {
    for (int i = 0; i < steps; ++i) {
      TaskSample s = at(0, 0.01, 0.01);
      s.max_wall_force = f;
      s.max_wall_force_at = p;
      s.max_wall_force_branch = branch;
      s.max_wall_force_arc_length = arc;
      tr.update(s);
    }
  };
  run(1000, 0.2, Vec3(0.01, 0, 0), 0, 0.01);
  run(200, 0.8, Vec3(0.02, 0, 0), 0, 0.02);
  run(100, 0.9, Vec3(0.03, 0.001, 0), 0, 0.03);  // the peak of the first exceedance
  run(1000, 0.1, Vec3(0.04, 0, 0), 0, 0.04);
  run(200, 0.7, Vec3(0.06, 0.02, 0), 1, 0.02);
  run(500, 0.5, Vec3(0.06, 0.03, 0), 1, 0.03);  // at the limit: not above it
  const TaskMetrics& m = tr.metrics();
  EXPECT_EQ(m.wall_force_limit, 0.5);
  EXPECT_EQ(m.exceedances, 2u);
  EXPECT_NEAR(m.exceedance_time, 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(m.peak_wall_force, 0.9);
  ASSERT_EQ(m.n_spots, 2);
  EXPECT_NEAR(m.spots[0].start_time, 1.0, 1e-9);
  EXPECT_NEAR(m.spots[0].duration, 0.3, 1e-9);
  EXPECT_DOUBLE_EQ(m.spots[0].peak_force, 0.9);
  EXPECT_DOUBLE_EQ(m.spots[0].position[0], 0.03);
  EXPECT_DOUBLE_EQ(m.spots[0].position[1], 0.001);
  EXPECT_DOUBLE_EQ(m.spots[0].arc_length, 0.03);
  EXPECT_NEAR(m.spots[1].start_time, 2.3, 1e-9);
  EXPECT_NEAR(m.spots[1].duration, 0.2, 1e-9);
  EXPECT_EQ(m.spots[1].branch_index, 1);
  EXPECT_DOUBLE_EQ(m.spots[1].position[1], 0.02);
}

TEST(Task, KeepsTheFirstSpotsAndCountsTheRest) {
  TaskTracker tr(std::nullopt, make_tree(), 0.5);
  for (int k = 0; k < kMaxExceedanceSpots + 6; ++k) {
    TaskSample s = at(0, 0.01, 0.01);
    s.max_wall_force = 1.0;
    tr.update(s);
    s.max_wall_force = 0.0;
    tr.update(s);
  }
  EXPECT_EQ(tr.metrics().exceedances, static_cast<std::uint64_t>(kMaxExceedanceSpots + 6));
  EXPECT_EQ(tr.metrics().n_spots, kMaxExceedanceSpots);
  EXPECT_NEAR(tr.metrics().exceedance_time, (kMaxExceedanceSpots + 6) * kDt, 1e-12);
}

TEST(Task, DetectsBucklingWhenTheTipStallsWhileTheHandPushes) {
  TaskTracker tr(std::nullopt, make_tree(), 0.5);
  // 20 mm of push with the tip following (1:1): no event
  for (int i = 1; i <= 1000; ++i) tr.update(at(0, 0.02 * i * kDt, 0.02 * i * kDt));
  EXPECT_EQ(tr.metrics().buckling_events, 0u);
  EXPECT_EQ(tr.metrics().prolapse_events, 0u);
  // then 20 mm more of push with the tip stuck at 20 mm: the tip made less than a quarter of
  // the last 10 mm of hand advance once the hand is 7.5 mm past the stall (2.5 mm of the
  // window still had the tip moving), i.e. at 27.5 mm -> t = 1.375 s; one event
  double t_event = -1;
  for (int i = 1001; i <= 2000; ++i) {
    tr.update(at(0, 0.02, 0.02 * i * kDt));
    if (t_event < 0 && tr.metrics().buckling_events == 1) t_event = i * kDt;
  }
  EXPECT_EQ(tr.metrics().buckling_events, 1u);
  EXPECT_NEAR(t_event, 1.375, 0.051);  // the window is sampled every 1 mm = 0.05 s
  ASSERT_EQ(tr.metrics().n_tip_events, 1);
  EXPECT_EQ(tr.metrics().tip_events[0].kind, TipEventKind::kBuckling);
  EXPECT_NEAR(tr.metrics().tip_events[0].hand_advance, 0.010, 1.1e-3);
  // the tip moves again 1:1: the event ends; a second stall counts again
  for (int i = 1; i <= 1000; ++i) tr.update(at(0, 0.02 + 0.02 * i * kDt, 0.04 + 0.02 * i * kDt));
  for (int i = 1; i <= 1000; ++i) tr.update(at(0, 0.04, 0.06 + 0.02 * i * kDt));
  EXPECT_EQ(tr.metrics().buckling_events, 2u);
  EXPECT_EQ(tr.metrics().prolapse_events, 0u);
}

TEST(Task, DetectsProlapseWhenTheTipGoesBackWhileTheHandPushes) {
  TaskTracker tr(std::nullopt, make_tree(), 0.5);
  for (int i = 1; i <= 1000; ++i) tr.update(at(0, 0.02 * i * kDt, 0.02 * i * kDt));
  // over 1 mm of push the tip flips back 5 mm (20 -> 15 mm), then follows the hand again:
  // 5 mm below its deepest point of the window, more than the 3 mm rule -> one prolapse
  for (int i = 1; i <= 50; ++i) tr.update(at(0, 0.02 - 1e-4 * i, 0.02 + 2e-5 * i));
  for (int i = 1; i <= 500; ++i) tr.update(at(0, 0.015 + 2e-5 * i, 0.021 + 2e-5 * i));
  EXPECT_EQ(tr.metrics().prolapse_events, 1u);
  EXPECT_EQ(tr.metrics().buckling_events, 0u);  // the tip kept 4 of 10 mm: not a buckling
  ASSERT_EQ(tr.metrics().n_tip_events, 1);
  EXPECT_EQ(tr.metrics().tip_events[0].kind, TipEventKind::kProlapse);
  // seen at the first window sample after the flip (samples every 1 mm of hand = 0.05 s), the
  // deepest sample at most 1 mm of hand (1 mm of tip) before the 20 mm peak: a drop of 4-5 mm
  const TipEvent& e = tr.metrics().tip_events[0];
  EXPECT_GE(e.tip_advance, -0.005 - 1e-12);
  EXPECT_LE(e.tip_advance, -0.004 + 1e-12);
  EXPECT_GE(e.time, 1.05 - 1e-9);
  EXPECT_LE(e.time, 1.10 + 1e-9);
  // pulling back with the tip following is no event: the window restarts
  for (int i = 1; i <= 500; ++i) tr.update(at(0, 0.025 - 2e-5 * i, 0.031 - 2e-5 * i));
  EXPECT_EQ(tr.metrics().prolapse_events, 1u);
  EXPECT_EQ(tr.metrics().buckling_events, 0u);
}

TEST(Task, AddsUpTheHandsPathAndRotation) {
  TaskTracker tr(std::nullopt, make_tree(), 0.5);
  auto hand = [&](double ins, double rot) {
    TaskSample s = at(0, 0.01, ins);
    s.rotation = rot;
    tr.update(s);
  };
  hand(0.0, 0.0);
  for (int i = 1; i <= 300; ++i) hand(1e-4 * i, 0.0);              // push 30 mm
  for (int i = 1; i <= 100; ++i) hand(0.03 - 1e-4 * i, 0.01 * i);  // pull 10 mm, turn +1 rad
  for (int i = 1; i <= 200; ++i) hand(0.02, 1.0 - 0.01 * i);       // turn -2 rad
  EXPECT_NEAR(tr.metrics().insertion_path_length, 0.040, 1e-12);
  EXPECT_NEAR(tr.metrics().total_rotation, 3.0, 1e-12);
}

TEST(Task, RefusesABadTargetIndex) {
  EXPECT_THROW(TaskTracker(make_task(7, 0.03, 0.01, 10), make_tree(), 0.5), std::invalid_argument);
}

}  // namespace
}  // namespace af
