// The MuJoCo reference model against closed forms: the capsule chain bends like the rod, stays in
// the tube through the paper's bend, and writes the documented trace.
#include "angioforce/reference/reference.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <string>

#include "angioforce/io/trace.hpp"
#include "angioforce/sim/trajectory.hpp"
#include "angioforce/vessel/tube_lumen.hpp"

namespace af {
namespace {

Model bend_model(const std::string& instrument) {
  ModelSpec spec;
  spec.name = "bend-test";
  Phantom ph = make_bend(BendParams{});
  spec.lumen = std::make_shared<TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = instrument_preset(instrument);
  spec.dt = 1.0e-3;
  return build_model(spec);
}

// A chain clamped at the driven end and loaded at the tip deflects like the Euler-Bernoulli
// cantilever, delta = F L^3 / (3 E I): the joint stiffness EI/l (2EI/l at the clamp) is right.
TEST(ReferenceChain, CantileverTipDeflectionMatchesRod) {
  const Model m = bend_model("paper-guidewire");
  ReferenceOptions opt;
  opt.n_segments = 20;
  opt.with_wall = false;
  opt.chain_length = 0.08;
  ReferenceSim sim(m, opt, opt.chain_length, opt.chain_length);
  const double ei = m.spec.instrument.bending_stiffness();
  const double len = sim.chain_length();
  // a load that bends the tip by 1 % of the length: linear regime
  const double f = 0.03 * ei / (len * len);
  const Vec3 dir = m.spec.access.direction.normalized();
  const Vec3 side = any_orthogonal(dir);
  const Vec3 tip0 = sim.tip_position();
  sim.set_tip_force(f * side);
  for (int i = 0; i < 2000; ++i) sim.step(DeviceInput{opt.chain_length, 0.0});
  const double expected = f * len * len * len / (3.0 * ei);
  const double delta = (sim.tip_position() - tip0).dot(side);
  EXPECT_NEAR(delta, expected, 0.05 * expected) << "F = " << f << " N, L = " << len << " m";
}

// The torsion joints carry GJ / l (the twist mapping of docs/reference-engine.md).
TEST(ReferenceChain, TwistJointsCarryGJOverL) {
  const Model m = bend_model("paper-guidewire");
  ReferenceOptions opt;
  opt.n_segments = 10;
  opt.with_wall = false;
  opt.chain_length = 0.05;
  const std::string xml = build_mjcf(m, opt, 0.05);
  const double k_twist = m.spec.instrument.torsional_stiffness() / (0.05 / 10);
  char buf[64];
  std::snprintf(buf, sizeof buf, "stiffness=\"%.12g\"", k_twist);
  EXPECT_NE(xml.find(buf), std::string::npos) << buf;
}

TEST(ReferenceModel, MeshLumenIsRejectedClearly) {
  Model m = bend_model("paper-catheter");
  ReferenceOptions opt;
  // a lumen that is not a TubeLumen
  struct Other final : Lumen {
    CenterlineTree tree;
    void query_batch(std::span<const Vec3>, std::span<LumenSample>,
                     std::span<std::int32_t>) const noexcept override {}
    const CenterlineTree& centerline() const noexcept override { return tree; }
    void bounds(Vec3& lo, Vec3& hi) const noexcept override { lo = hi = Vec3::Zero(); }
  };
  m.spec.lumen = std::make_shared<Other>();
  try {
    (void)build_mjcf(m, opt, 0.05);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mesh/CT lumens are out of scope"), std::string::npos)
        << e.what();
  }
  opt.n_segments = 200;
  m = bend_model("paper-catheter");
  EXPECT_THROW((void)build_mjcf(m, opt, 0.05), std::invalid_argument);
}

// Pushed through the paper's bend, the catheter stays inside the tube: the instrument surface
// never sinks into the wall deeper than the capped deformation (capsule centre clearance
// >= r - max_deformation), forces stay finite and Coulomb, the wall pushes back.
TEST(ReferenceBend, CatheterStaysInsideTheTubeThroughTheBend) {
  const Model m = bend_model("paper-catheter");
  ReferenceOptions opt;
  opt.n_segments = 24;
  const double speed = 0.03;    // [m/s]
  const double duration = 3.0;  // [s] reaches 9 cm: through the bend into the outlet
  ReferenceSim sim(m, opt, speed * duration);
  const double tol = m.spec.forces.collision.max_deformation - m.spec.instrument.radius;
  double worst = 1e9, max_fc = 0.0, max_fp = 0.0;
  int max_contacts = 0;
  double fc_sliding = 0.0, ff_sliding = 0.0;
  const double mu = m.spec.forces.friction.mu;
  const auto n = static_cast<int>(std::lround(duration / m.spec.dt));
  for (int i = 1; i <= n; ++i) {
    const double q = speed * i * m.spec.dt;
    const StepReport r = sim.step(DeviceInput{q, 0.0});
    ASSERT_TRUE(std::isfinite(r.f_collision) && std::isfinite(r.f_friction) &&
                std::isfinite(r.f_proximal) && all_finite(r.p_tip))
        << "step " << i;
    for (const Vec3& c : sim.capsule_centres()) {
      // only what is past the access point is in the vessel
      if ((c - m.spec.access.point).dot(m.spec.access.direction) < 0.0) continue;
      worst = std::min(worst, m.spec.lumen->query(c).clearance);
    }
    // friction stays inside the Coulomb cone at every step
    EXPECT_LE(r.f_friction, mu * r.f_collision * (1.0 + 1e-6) + 1e-9) << "step " << i;
    if (i > n / 2) {
      fc_sliding += r.f_collision;
      ff_sliding += r.f_friction;
    }
    max_fc = std::max(max_fc, r.f_collision);
    max_fp = std::max(max_fp, r.f_proximal);
    max_contacts = std::max(max_contacts, r.contacts);
  }
  EXPECT_GE(worst, -tol) << "deepest capsule centre clearance " << worst << " m";
  EXPECT_GT(max_contacts, 0) << "the catheter never touched the bend";
  EXPECT_GT(max_fc, 0.0);
  EXPECT_GT(max_fp, 0.0) << "the wall's resistance must reach the hand";
  // while the catheter slides along the wall, friction is Coulomb: F_f = mu F_c (paper eq. 3)
  ASSERT_GT(fc_sliding, 0.0);
  EXPECT_NEAR(ff_sliding / fc_sliding, mu, 0.1 * mu);
  // the tip went around the bend into the outlet
  const LumenSample tip = m.spec.lumen->query(sim.tip_position());
  const BendParams bp;
  EXPECT_GT(tip.arc_length, bp.inlet_length + bp.bend_radius * bp.bend_angle);
  std::printf(
      "worst centre clearance %.3g mm, max f_collision %.3g N, max f_proximal %.3g N, "
      "max contacts %d\n",
      worst * 1e3, max_fc, max_fp, max_contacts);
}

TEST(ReferenceTrace, HasTheDocumentedColumnsWithFlowEmpty) {
  const Model m = bend_model("paper-catheter");
  ReferenceOptions opt;
  opt.n_segments = 12;
  const Trajectory traj = make_constant_speed(0.01, 0.2);
  const std::vector<StepReport> reps = run_reference(m, traj, opt);
  ASSERT_EQ(reps.size(), 200u);
  EXPECT_NEAR(reps.back().t, 0.2, 1e-9);
  EXPECT_NEAR(reps.back().insertion, 0.002, 1e-12);
  EXPECT_TRUE(std::isnan(reps.back().f_blood));
  const std::string path = std::string(AF_BINARY_DIR) + "/reference_trace_test.csv";
  write_trace_csv(path, reps);
  std::ifstream in(path);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_EQ(header, trace_header());
  // t,insertion,rotation,tip_x,tip_y,tip_z,f_collision,f_friction,f_blood,f_viscous,...
  int commas = 0;
  std::size_t pos = 0;
  for (; pos < row.size() && commas < 8; ++pos)
    if (row[pos] == ',') ++commas;
  EXPECT_EQ(row.substr(pos, 2), ",,") << "blood and viscous must be empty: " << row;
  const std::vector<TraceRow> back = read_trace_csv(path);
  ASSERT_EQ(back.size(), reps.size());
  EXPECT_NEAR(back.back().p_tip.x(), reps.back().p_tip.x(), 1e-12);
}

}  // namespace
}  // namespace af
