// Steering by twist: the angled-tip guidewire pushed over the built-in aortic arch from the
// femoral access goes into the branch its handle rotation aims it at. Each shipped trajectory
// runs through the path `angioforce simulate --scenario aortic-arch --set
// instrument.preset=guidewire-035-angled --trajectory FILE` takes (load_scenario with the same
// overrides, build_model, simulate); docs/scenario.md "Steering by twist".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "angioforce/io/scenario.hpp"
#include "angioforce/sim/simulate.hpp"

namespace af {
namespace {

constexpr const char* kPreset = "guidewire-035-angled";

struct SteerRun {
  std::vector<StepReport> reports;
  std::vector<std::string> branch_names;  // index: the trace's tip_branch
};

// one shipped trajectory on aortic-arch, run once per test program
const SteerRun& run_trajectory(const std::string& name) {
  static std::map<std::string, SteerRun> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  const std::string file = std::string(AF_SOURCE_DIR) + "/scenarios/trajectories/" + name + ".csv";
  // the overrides the CLI's --set instrument.preset=... and --trajectory FILE become
  const Scenario sc =
      load_scenario("aortic-arch", {std::string("instrument.preset=\"") + kPreset + "\"",
                                    "trajectory={}", "trajectory.file=\"" + file + "\""});
  const Model m = build_model(sc.spec);
  SteerRun r;
  r.reports = simulate(m, *sc.trajectory, SimulateOptions{});
  for (const Branch& b : sc.spec.lumen->centerline().branches) r.branch_names.push_back(b.name);
  return cache.emplace(name, std::move(r)).first->second;
}

std::string final_branch(const SteerRun& r) {
  const int b = r.reports.back().tip_branch;
  if (b < 0 || b >= static_cast<int>(r.branch_names.size())) return "(none)";
  return r.branch_names[static_cast<std::size_t>(b)];
}

// the report at time t [s] (rows are one step apart)
const StepReport& at_time(const SteerRun& r, double t) {
  for (const StepReport& x : r.reports)
    if (x.t >= t - 1e-9) return x;
  return r.reports.back();
}

double deg(double rad) { return rad * 180.0 / kPi; }

TEST(Steering, TheRotationAloneChoosesTheArchBranch) {
  const SteerRun& lsa = run_trajectory("arch-angled-lsa");
  const SteerRun& lcca = run_trajectory("arch-angled-lcca");
  ASSERT_EQ(lsa.reports.size(), lcca.reports.size());
  // the same push: only the rotation differs between the two files
  double max_dq = 0.0, max_drot = 0.0;
  for (std::size_t i = 0; i < lsa.reports.size(); ++i) {
    max_dq = std::max(max_dq, std::abs(lsa.reports[i].insertion - lcca.reports[i].insertion));
    max_drot = std::max(max_drot, std::abs(lsa.reports[i].rotation - lcca.reports[i].rotation));
  }
  EXPECT_EQ(max_dq, 0.0);
  EXPECT_NEAR(deg(max_drot), 180.0, 1e-3);  // -60 deg against +120 deg (files: 6 decimals)
  for (const SteerRun* r : {&lsa, &lcca}) {
    const StepReport& e = r->reports.back();
    std::printf(
        "measured: rotation %+.0f deg -> tip_branch %d (%s), tip_rotation %+.1f deg, "
        "insertion %.3f m\n",
        deg(e.rotation), e.tip_branch, final_branch(*r).c_str(), deg(e.tip_rotation), e.insertion);
  }
  // turned toward the outer curvature the tip drops into the first branch, the left
  // subclavian; turned the other way it misses that ostium and takes the next one
  EXPECT_EQ(final_branch(lsa), "left-subclavian");
  EXPECT_EQ(final_branch(lcca), "left-common-carotid");
}

TEST(Steering, TheTipTurnsWithTheHandBelowTheArch) {
  // in the descending aorta, half a second after the handle stopped turning, the tip's
  // material frame has turned by the hand's rotation within the straight-tube rule (2 deg)
  for (const char* name : {"arch-angled-lsa", "arch-angled-lcca"}) {
    const SteerRun& r = run_trajectory(name);
    const StepReport& e = at_time(r, 12.5);
    double peak_torque = 0.0;
    for (const StepReport& x : r.reports)
      if (x.t >= 10.0 && x.t <= 12.0)
        peak_torque = std::max(peak_torque, std::abs(x.torque_proximal));
    std::printf(
        "measured: %s at t = %.2f s: rotation %+.2f deg, tip_rotation %+.2f deg, lag at "
        "12 s %.2f deg, peak |torque_proximal| while turning %.3g N m\n",
        name, e.t, deg(e.rotation), deg(e.tip_rotation),
        deg(at_time(r, 12.0).rotation - at_time(r, 12.0).tip_rotation), peak_torque);
    EXPECT_NEAR(deg(e.tip_rotation), deg(e.rotation), 2.0) << name;
    EXPECT_EQ(r.branch_names.at(static_cast<std::size_t>(e.tip_branch)),
              "descending-thoracic-aorta")
        << name;
    // turning against wall friction takes a torque at the hand
    EXPECT_GT(peak_torque, 0.0) << name;
  }
}

}  // namespace
}  // namespace af
