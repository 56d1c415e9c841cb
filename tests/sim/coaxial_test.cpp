// Coaxial sets (docs/physics.md §8): a catheter over a guidewire against closed forms (the
// two-rod bending-stiffness ratio, the capstan law with the inter-device mu), no tunnelling,
// following a parked wire into a branch, determinism and no allocation.
#include "angioforce/sim/coaxial.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "../common/alloc_counter.hpp"
#include "angioforce/vessel/tube_lumen.hpp"
#include "test_lumens.hpp"

namespace af {
namespace {

constexpr double kDeg = kPi / 180.0;

// a uniform 5F-sized tube whose distal section carries an angle; E sets EI
InstrumentParams shaped_catheter(double angle, double bend_length, double angle_distance, double e,
                                 double r_inner) {
  InstrumentParams p;
  p.name = "test-catheter";
  p.length = 0.2;
  p.n_nodes = 201;
  p.poisson_ratio = 0.4;
  Section tip;
  tip.length = 0.06;
  tip.radius = 0.8333e-3;
  tip.inner_radius = r_inner;
  tip.young_modulus = e;
  tip.density = 1100.0;
  tip.shape = RestShape::kAngled;
  tip.angle = angle;
  tip.angle_distance = angle_distance;
  tip.bend_length = bend_length;
  Section shaft = tip;
  shaft.shape = RestShape::kStraight;
  shaft.length = 0.5;
  p.sections = {tip, shaft};
  p.radius = tip.radius;
  p.inner_radius = tip.inner_radius;
  p.young_modulus = e;
  p.density = tip.density;
  return p;
}

InstrumentParams straight_wire(double r, double ei, double length, int nodes) {
  InstrumentParams p;
  p.name = "test-wire";
  p.radius = r;
  p.young_modulus = ei / (kPi / 4.0 * r * r * r * r);
  p.density = 6450.0;
  p.length = length;
  p.n_nodes = nodes;
  return p;
}

double ei_of(const InstrumentParams& p) { return p.at(0.0).ei; }

// angle between the tip edge of instrument k and the access direction [rad]
double tip_angle(const CoaxialModel& m, const CoaxialState& s, int k) {
  const auto& x = s.s[k].x;
  const Vec3 t = (x.back() - x[x.size() - 2]).normalized();
  return std::acos(std::clamp(t.dot(m.models[k].spec.access.direction), -1.0, 1.0));
}

ModelSpec free_space_base() {
  ModelSpec base;
  base.lumen = std::make_shared<test::FreeSpaceLumen>();
  base.access.point = Vec3::Zero();
  base.access.direction = Vec3::UnitX();
  base.forces.blood.viscosity = 0.0;
  return base;
}

TEST(Coaxial, StiffWireStraightensTheCatheterTipByTheStiffnessRatio) {
  // a straight wire of EI_w inside a catheter of EI_c with a rest angle theta over its bend: with
  // (nearly) no clearance both take the curvature of the combined beam, EI_c kappa_c /
  // (EI_c + EI_w), so the tip angle is theta EI_c / (EI_c + EI_w). Then pulling the wire back
  // restores the catheter's own angle.
  const double theta = 60.0 * kDeg;
  const InstrumentParams cath = shaped_catheter(theta, 0.02, 0.02, 0.2e9, 0.5e-3);
  const double ei_c = ei_of(cath);
  const InstrumentParams wire = straight_wire(0.49e-3, 3.0 * ei_c, 0.25, 251);  // 10 um gap
  CoaxialParams dev;
  const CoaxialModel m =
      build_coaxial_model(make_coaxial_spec(free_space_base(), {cath, wire}, dev));
  CoaxialState s = make_coaxial_state(m);
  CoaxialWorkspace w = make_coaxial_workspace(m);
  std::array<DeviceInput, 2> in{DeviceInput{0.1, 0.0}, DeviceInput{0.04, 0.0}};
  feed_to(m, s, w, in, 2.0);
  feed_to(m, s, w, in, 1.0);
  const double free_angle = tip_angle(m, s, 0);
  std::printf("measured: catheter alone %.3f deg (rest %.3f)\n", free_angle / kDeg, theta / kDeg);
  EXPECT_NEAR(free_angle, theta, 0.02 * theta);
  in[1].insertion = 0.098;  // the wire's tip 2 mm short of the catheter's
  feed_to(m, s, w, in, 2.0);
  feed_to(m, s, w, in, 2.0);
  const double expected = theta * ei_c / (ei_c + ei_of(wire));
  const double with_wire = tip_angle(m, s, 0);
  std::printf("measured: with the wire %.3f deg (stiffness ratio %.3f deg), device contacts %d\n",
              with_wire / kDeg, expected / kDeg, s.device[1].contacts);
  EXPECT_NEAR(with_wire, expected, 0.05 * expected);
  in[1].insertion = 0.04;
  feed_to(m, s, w, in, 2.0);
  feed_to(m, s, w, in, 2.0);
  const double back = tip_angle(m, s, 0);
  std::printf("measured: wire pulled back %.3f deg\n", back / kDeg);
  EXPECT_NEAR(back, theta, 0.02 * theta);
}

// a catheter lying in a bend of angle theta (held by a stiff vessel wall), a soft wire inside it
// under tip tension T pulled back through it: T_pull = T e^{mu_device theta} (capstan)
struct CapstanRun {
  double ratio = 0.0;
  double max_gap_excess = 0.0;  // [m] largest wire-axis distance past the lumen wall
};
CapstanRun capstan_in_catheter(double mu, double theta, double pull_speed) {
  BendParams bp;
  bp.inlet_length = 0.04;
  bp.bend_radius = 0.03;
  bp.bend_angle = theta;
  bp.outlet_length = 0.12;
  bp.radius = 2e-3;
  bp.max_arc_step = 0.25 * kDeg;
  const Phantom ph = make_bend(bp);
  ModelSpec base;
  base.lumen = std::make_shared<TubeLumen>(ph.tree);
  base.access = ph.access;
  base.forces.blood.viscosity = 0.0;
  base.forces.collision.max_deformation = 1e-4;
  base.forces.collision.stiff_wall_stiffness = 1e6;
  InstrumentParams cath = shaped_catheter(0.0, 0.004, 0.01, 1.0e9, 0.5e-3);
  cath.sections.resize(1);
  cath.sections[0].shape = RestShape::kStraight;
  cath.length = 0.3;
  cath.n_nodes = 301;
  InstrumentParams wire = straight_wire(0.45e-3, 1e9 * kPi / 4.0 * std::pow(0.45e-3, 4), 0.35, 351);
  CoaxialParams dev;
  dev.mu = mu;
  const CoaxialModel m = build_coaxial_model(make_coaxial_spec(base, {cath, wire}, dev));
  CoaxialState s = make_coaxial_state(m);
  CoaxialWorkspace w = make_coaxial_workspace(m);
  const double arc = bp.bend_radius * theta;
  const double q_cath = bp.inlet_length + arc + 0.02;
  double q_wire = q_cath + 0.06;
  std::array<DeviceInput, 2> in{DeviceInput{q_cath, 0.0}, DeviceInput{q_wire, 0.0}};
  feed_to(m, s, w, in, q_wire / 0.05);
  const double tension = 0.5;
  const Vec3 outlet(std::cos(theta), std::sin(theta), 0.0);
  s.f_user[1].back() = tension * outlet;
  for (int j = 0; j < 1500; ++j) step(m, s, w, in);
  CapstanRun run;
  double pull = 0.0;
  int samples = 0;
  const double r_gap = 0.5e-3 - 0.45e-3;
  const int steps = static_cast<int>(0.02 / (pull_speed * m.models[0].spec.dt));
  for (int j = 0; j < steps; ++j) {
    in[1].insertion -= pull_speed * m.models[0].spec.dt;
    step(m, s, w, in);
    if (j >= steps / 2) {
      pull += -s.s[1].report.f_proximal;
      ++samples;
    }
    // every wire node inside the catheter's covered length stays in its lumen
    const auto& xc = s.s[0].x;
    const auto& xw = s.s[1].x;
    for (std::size_t i = 0; i < xw.size(); ++i) {
      const double a = in[1].insertion - m.models[1].u[i];
      if (a < 0.002 || a > q_cath - 0.002) continue;
      double best = 1e9;
      for (std::size_t jc = 0; jc + 1 < xc.size(); ++jc) {
        const Vec3 ab = xc[jc + 1] - xc[jc];
        const double t = std::clamp((xw[i] - xc[jc]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        best = std::min(best, (xc[jc] + t * ab - xw[i]).norm());
      }
      run.max_gap_excess = std::max(run.max_gap_excess, best - r_gap);
    }
  }
  run.ratio = pull / samples / tension;
  return run;
}

TEST(Coaxial, PullingAWireThroughACatheterInABendFollowsTheCapstanLaw) {
  for (const double mu : {0.05, 0.2}) {
    const double theta = kPi / 2.0;
    const double expected = std::exp(mu * theta);
    const CapstanRun r = capstan_in_catheter(mu, theta, 5e-3);
    std::printf(
        "measured: wire through catheter, mu %.2f over %.0f deg: %.4f (e^mu theta %.4f); "
        "wire axis at most %.2f um past the lumen wall\n",
        mu, theta / kDeg, r.ratio, expected, r.max_gap_excess * 1e6);
    EXPECT_NEAR(r.ratio, expected, 0.05 * expected) << "mu " << mu;
  }
}

TEST(Coaxial, WireNeverTunnelsThroughTheCatheterWallAtClinicalSpeed) {
  // 0.1 m/s relative speed: the wire's axis never leaves the catheter's lumen by more than the
  // wire's own radius (the wire surface never passes through the catheter's inner wall)
  const CapstanRun r = capstan_in_catheter(0.05, kPi / 2.0, 0.1);
  std::printf("measured: at 0.1 m/s the wire axis is at most %.2f um past the lumen wall\n",
              r.max_gap_excess * 1e6);
  EXPECT_LT(r.max_gap_excess, 0.45e-3);
  EXPECT_LT(r.max_gap_excess, 0.05e-3);  // and by less than the clearance's size
}

CoaxialModel arch_set(const char* catheter, const char* wire) {
  // the built-in aortic-arch scenario's vessel (its phantom with the default parameters)
  static const Phantom ph = make_aortic_arch(AorticArchParams{});
  ModelSpec base;
  base.lumen = std::make_shared<TubeLumen>(ph.tree);
  base.access = ph.access;
  InstrumentParams c = instrument_preset(catheter);
  InstrumentParams g = instrument_preset(wire);
  return build_coaxial_model(make_coaxial_spec(base, {c, g}, {}));
}

TEST(Coaxial, TwoRunsAreBitIdenticalAndAStepAllocatesNothing) {
  const CoaxialModel m = arch_set("catheter-5fr-cobra2", "guidewire-035-angled");
  auto run = [&](bool count, long& allocs) {
    CoaxialState s = make_coaxial_state(m);
    CoaxialWorkspace w = make_coaxial_workspace(m);
    std::vector<CoaxialStepReport> out;
    out.reserve(1200);
    std::array<DeviceInput, 2> in{};
    for (int j = 0; j < 600; ++j) {
      in[0] = DeviceInput{j * 2e-4, 0.0};
      in[1] = DeviceInput{j * 2.5e-4, 1e-3 * j};
      step(m, s, w, in);
      out.push_back(report_of(s));
    }
    allocs = !count ? 0 : allocations_during([&] {
      for (int j = 0; j < 500; ++j) {
        in[0].insertion += 2e-4;
        in[1].insertion += 2.5e-4;
        step(m, s, w, in);
        out.push_back(report_of(s));
      }
    });
    return out;
  };
  long a1 = 0, a2 = 0;
  const auto r1 = run(true, a1);
  const auto r2 = run(true, a2);
  EXPECT_EQ(a1, 0);
  ASSERT_EQ(r1.size(), r2.size());
  int device_steps = 0;
  for (std::size_t i = 0; i < r1.size(); ++i) {
    for (int k = 0; k < 2; ++k) {
      ASSERT_EQ(std::memcmp(&r1[i].instrument[k].f_proximal, &r2[i].instrument[k].f_proximal,
                            sizeof(double)),
                0)
          << "row " << i;
      ASSERT_EQ(std::memcmp(&r1[i].instrument[k].p_tip, &r2[i].instrument[k].p_tip, sizeof(Vec3)),
                0)
          << "row " << i;
      ASSERT_EQ(r1[i].device[k].f_normal, r2[i].device[k].f_normal);
      ASSERT_EQ(r1[i].device[k].f_friction, r2[i].device[k].f_friction);
      ASSERT_EQ(r1[i].device[k].contacts, r2[i].device[k].contacts);
    }
    if (r1[i].device[1].contacts > 0) ++device_steps;
  }
  EXPECT_GT(device_steps, 100);  // the wire did touch the catheter's lumen
  EXPECT_GT(r1.back().instrument[0].contacts, 0);
}

TEST(Coaxial, CatheterAdvancedOverAParkedWireFollowsItIntoTheBranch) {
  // the angled wire is steered into the left subclavian as in the shipped arch-angled-lsa.csv
  // (push to 0.50 m, turn -60 deg, push to 0.62 m) with the Cobra parked at 0.40 m in the
  // descending aorta, pushed 6 cm deeper and held; then the catheter is advanced over it
  const CoaxialModel m = arch_set("catheter-5fr-cobra2", "guidewire-035-angled");
  CoaxialState s = make_coaxial_state(m);
  CoaxialWorkspace w = make_coaxial_workspace(m);
  const auto& branches = m.models[0].spec.lumen->centerline().branches;
  auto name = [&](int b) {
    return b >= 0 && b < static_cast<int>(branches.size()) ? branches[b].name : std::string("-");
  };
  std::array<DeviceInput, 2> in{DeviceInput{0.40, 0.0}, DeviceInput{0.50, 0.0}};
  feed_to(m, s, w, in, 10.0);
  in[1].rotation = -60.0 * kDeg;
  feed_to(m, s, w, in, 2.0);
  in[1].insertion = 0.62;
  feed_to(m, s, w, in, 6.0);
  in[1].insertion = 0.68;
  feed_to(m, s, w, in, 3.0);
  const int wire_branch = s.s[1].report.tip_branch;
  std::printf("measured: wire parked in %s (tip_branch %d)\n", name(wire_branch).c_str(),
              wire_branch);
  ASSERT_EQ(name(wire_branch), "left-subclavian");
  in[0].insertion = 0.62;
  feed_to(m, s, w, in, 9.0);
  feed_to(m, s, w, in, 1.0);
  const int cath_branch = s.s[0].report.tip_branch;
  std::printf("measured: catheter tip in %s (tip_branch %d), wire still in %s; faults %llu/%llu\n",
              name(cath_branch).c_str(), cath_branch, name(s.s[1].report.tip_branch).c_str(),
              static_cast<unsigned long long>(s.s[0].n_faults),
              static_cast<unsigned long long>(s.s[1].n_faults));
  EXPECT_EQ(name(cath_branch), "left-subclavian");
  EXPECT_EQ(s.s[1].report.tip_branch, wire_branch);
  EXPECT_EQ(s.s[0].n_faults + s.s[1].n_faults, 0u);
}

}  // namespace
}  // namespace af
