// The C ABI is a thin layer: stepping a scenario's trajectory through it gives af::simulate's
// reports bit for bit (the engine nobody here re-implemented), and a JSON-string scenario gives
// the same model as its file.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "../common/alloc_counter.hpp"
#include "angioforce/angioforce.h"
#include "angioforce/io/scenario.hpp"
#include "angioforce/sim/simulate.hpp"

namespace {

std::vector<af_report> run_abi(af_sim sim) {
  std::size_t n = 0;
  EXPECT_EQ(af_sim_trajectory(sim, nullptr, 0, &n), AF_OK) << af_last_error();
  std::vector<double> in(2 * n);
  EXPECT_EQ(af_sim_trajectory(sim, in.data(), n, &n), AF_OK) << af_last_error();
  std::vector<af_report> out(n);
  EXPECT_EQ(af_sim_run(sim, in.data(), n, out.data(), n), AF_OK) << af_last_error();
  return out;
}

void expect_same(const std::vector<af_report>& abi, const std::vector<af::StepReport>& ref) {
  ASSERT_EQ(abi.size(), ref.size());
  for (std::size_t i = 0; i < ref.size(); ++i) {
    const af_report& a = abi[i];
    const af::StepReport& r = ref[i];
    // bit for bit: == on doubles (no tolerance), every trace column
    ASSERT_EQ(a.t, r.t) << i;
    ASSERT_EQ(a.insertion, r.insertion) << i;
    ASSERT_EQ(a.rotation, r.rotation) << i;
    ASSERT_EQ(a.tip[0], r.p_tip.x()) << i;
    ASSERT_EQ(a.tip[1], r.p_tip.y()) << i;
    ASSERT_EQ(a.tip[2], r.p_tip.z()) << i;
    ASSERT_EQ(a.f_collision, r.f_collision) << i;
    ASSERT_EQ(a.f_friction, r.f_friction) << i;
    ASSERT_EQ(a.f_blood, r.f_blood) << i;
    ASSERT_EQ(a.f_viscous, r.f_viscous) << i;
    ASSERT_EQ(a.f_sum, r.f_sum) << i;
    ASSERT_EQ(a.f_fused, r.f_fused) << i;
    ASSERT_EQ(a.f_proximal, r.f_proximal) << i;
    ASSERT_EQ(a.torque_proximal, r.torque_proximal) << i;
    ASSERT_EQ(a.contacts, r.contacts) << i;
    ASSERT_EQ(a.max_deformation, r.max_deformation) << i;
    ASSERT_EQ(a.events, r.events) << i;
    ASSERT_EQ(a.tip_rotation, r.tip_rotation) << i;
    ASSERT_EQ(a.tip_branch, r.tip_branch) << i;
  }
}

TEST(CapiSimulate, BendEqualsSimulateBitForBit) {
  const af::Scenario sc = af::load_scenario("bend");
  const af::Model m = af::build_model(sc.spec);
  const auto ref = af::simulate(m, *sc.trajectory);
  af_sim sim = nullptr;
  ASSERT_EQ(af_sim_create("bend", nullptr, 0, &sim), AF_OK) << af_last_error();
  expect_same(run_abi(sim), ref);
  EXPECT_EQ(af_sim_destroy(sim), AF_OK);
}

TEST(CapiSimulate, OverridesAndJsonTextGoThroughTheSameLoader) {
  const char* ov[] = {"instrument.n_nodes=60", "trajectory.duration_s=2"};
  const af::Scenario sc = af::load_scenario("bend", {ov[0], ov[1]});
  const auto ref = af::simulate(af::build_model(sc.spec), *sc.trajectory);
  ASSERT_EQ(ref.size(), 2000u);

  std::ifstream f(std::string(AF_SOURCE_DIR) + "/scenarios/bend.json");
  std::stringstream text;
  text << f.rdbuf();
  af_sim sim = nullptr;
  ASSERT_EQ(af_sim_create_json(text.str().c_str(), ov, 2, &sim), AF_OK) << af_last_error();
  std::int32_t n = 0;
  ASSERT_EQ(af_sim_node_count(sim, &n), AF_OK);
  EXPECT_EQ(n, 60);
  expect_same(run_abi(sim), ref);
  EXPECT_EQ(af_sim_destroy(sim), AF_OK);
}

TEST(CapiSimulate, FramesGiveEachNodesRadiusAndAnOrthonormalMaterialFrame) {
  // a sectioned wire: a 0.3 mm tip on a 0.5 mm shaft; the radius buffer is per node
  const char* ov[] = {
      "instrument.sections=[{\"length_m\": 0.02, \"radius_m\": 0.0003},"
      " {\"length_m\": 1.0, \"radius_m\": 0.0005}]",
      "instrument.length_m=0.1", "instrument.n_nodes=40"};
  af_sim sim = nullptr;
  ASSERT_EQ(af_sim_create("straight", ov, 3, &sim), AF_OK) << af_last_error();
  for (int i = 0; i < 200; ++i) ASSERT_EQ(af_sim_step(sim, 0.03, 0.5 * i / 200.0), AF_OK);
  std::int32_t n = 0;
  ASSERT_EQ(af_sim_node_count(sim, &n), AF_OK);
  std::vector<double> frames(9 * n), radius(n);
  ASSERT_EQ(af_sim_frames(sim, frames.data(), frames.size(), radius.data(), radius.size()), AF_OK);
  EXPECT_DOUBLE_EQ(radius[n - 1], 0.0003);  // the tip
  EXPECT_DOUBLE_EQ(radius[0], 0.0005);      // the hand's end
  for (std::int32_t i = 0; i < n; ++i) {
    const double* f = frames.data() + 9 * i;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += f[3 * a + k] * f[3 * b + k];
        EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, 1e-9) << "node " << i << " vectors " << a << b;
      }
    }
  }
  EXPECT_EQ(af_sim_destroy(sim), AF_OK);
}

// the real-time path through the ABI: stepping and reading allocate nothing (the engine's own
// step is allocation-free, tests/sim/no_allocation_test.cpp; the layer adds no allocation)
TEST(CapiSimulate, StepAndReadAllocateNothing) {
  af_sim sim = nullptr;
  ASSERT_EQ(af_sim_create("bend", nullptr, 0, &sim), AF_OK) << af_last_error();
  std::vector<double> xyz(3 * 200);
  af_report r;
  for (int i = 1; i <= 100; ++i) af_sim_step(sim, 1e-4 * i, 0.0);  // warm up
  int bad = 0;
  const long n = allocations_during([&] {
    for (int i = 101; i <= 1100; ++i) {
      bad += af_sim_step(sim, 1e-4 * i, 0.01 * i) != AF_OK;
      bad += af_sim_report(sim, &r, sizeof r) != AF_OK;
      bad += af_sim_nodes(sim, xyz.data(), xyz.size()) != AF_OK;
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(bad, 0);
  EXPECT_GT(r.contacts, 0);  // 0.11 m in: in contact with the bend
  EXPECT_EQ(af_sim_destroy(sim), AF_OK);
}

}  // namespace
