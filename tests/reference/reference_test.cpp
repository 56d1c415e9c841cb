// The MuJoCo reference model against closed forms: the capsule chain bends like the rod, stays in
// the tube through the paper's bend, and writes the documented trace.
#include "angioforce/reference/reference.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "angioforce/forces/forces.hpp"
#include "angioforce/io/trace.hpp"
#include "angioforce/motion.hpp"
#include "angioforce/sim/simulate.hpp"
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

// Clamped where our engine clamps it. The chain is fed through the sheath into a straight tube
// and loaded at the tip: with the joints behind the access point held straight it deflects like
// the Euler-Bernoulli cantilever of the free length, delta = F L^3 / (3 E I) (measured: -0.6 %
// at N = 30, +2.5 % at N = 60), as our rod does (its sheath prescribes the rod behind the
// access point). Held by the sheath's contacts alone the chain pivots in the sheath and bends
// ~1.6x as far, until its tip meets the wall (measured +64 %), which shows the check can fail.
TEST(ReferenceChain, ClampedAtTheAccessPointLikeOurRod) {
  ModelSpec spec;
  spec.name = "straight-test";
  Phantom ph = make_straight(StraightParams{});
  spec.lumen = std::make_shared<TubeLumen>(ph.tree);
  spec.access = ph.access;
  spec.instrument = instrument_preset("paper-catheter");
  spec.dt = 1.0e-3;
  const Model m = build_model(spec);
  const double len = 0.045;  // [m] free length, the bend experiment's lever at first contact
  const double ei = m.spec.instrument.bending_stiffness();
  // 1 mm of tip deflection: less than the 1.6 mm clearance, so the tip stays off the wall
  const double expected = 1.0e-3;
  const double f = 3.0 * ei * expected / (len * len * len);
  const Vec3 side = any_orthogonal(m.spec.access.direction.normalized());
  auto deflection = [&](bool clamp) {
    ReferenceOptions opt;
    opt.n_segments = 30;
    opt.clamp_at_access = clamp;
    ReferenceSim sim(m, opt, len, 0.0);
    const int n_feed = 2000;  // 2 s, quasi-static
    for (int i = 1; i <= n_feed; ++i) sim.step(DeviceInput{len * i / n_feed, 0.0});
    const Vec3 tip0 = sim.tip_position();
    sim.set_tip_force(f * side);
    StepReport r;
    for (int i = 0; i < 3000; ++i) r = sim.step(DeviceInput{len, 0.0});
    // (the pivoting chain reaches the wall: the wall then only limits how far it bends)
    if (clamp) {
      EXPECT_EQ(r.contacts, 0) << "the tip must stay off the wall";
    }
    return (sim.tip_position() - tip0).dot(side);
  };
  const double clamped = deflection(true);
  const double pivoting = deflection(false);
  std::printf(
      "cantilever in the sheath: closed form %.4f mm, clamped %.4f mm, sheath only %.4f mm\n",
      1e3 * expected, 1e3 * clamped, 1e3 * pivoting);
  EXPECT_NEAR(clamped, expected, 0.05 * expected);
  EXPECT_GT(pivoting, 1.3 * expected);
}

// Every wall contact carries the wall stiffness of the rod length it stands for. The catheter
// is pushed 6 cm, into the bend, and held: at rest each contact's force is its stiffness times
// its depth, so for each capsule sum_j f_j / depth_j over its soft-wall contacts is the
// stiffness the wall gives it, which must not exceed its element's K l / (2 r) (paper eq. 2 over
// the capsule's length; 5 % for the damping and the solver's tolerance). With the fixed
// per-contact K/2 a capsule on the bend's 1 mm arc pieces touches a dozen pieces, end caps
// included, and reads up to ~3x its element (measured), which shows the check can fail.
TEST(ReferenceContacts, ACapsuleCarriesItsElementStiffnessOnce) {
  const Model m = bend_model("paper-catheter");
  const double q_end = 0.06;  // [m]
  auto worst_ratio = [&](bool by_length) {
    ReferenceOptions opt;
    opt.n_segments = 30;
    opt.contacts_by_rod_length = by_length;
    ReferenceSim sim(m, opt, q_end, 0.0);
    const int n_push = 3000, n_hold = 1500;
    for (int i = 1; i <= n_push; ++i) sim.step(DeviceInput{q_end * i / n_push, 0.0});
    for (int i = 0; i < n_hold; ++i) sim.step(DeviceInput{q_end, 0.0});
    const double k_el =
        calc_wall_stiffness(m.spec.forces.collision.wall_modulus,
                            kPi * m.spec.instrument.radius * m.spec.instrument.radius,
                            m.spec.lumen->centerline().branches[0].wall_thickness[0]) *
        sim.segment_length() / (2.0 * m.spec.instrument.radius);
    std::vector<double> k(static_cast<std::size_t>(sim.n_segments()), 0.0);
    int n_contacts = 0;
    for (const ReferenceContact& c : sim.contacts()) {
      if (c.stiff || c.depth < 2.0e-5) continue;  // too shallow to read a stiffness from
      k[static_cast<std::size_t>(c.segment)] += c.normal_force / c.depth;
      ++n_contacts;
    }
    EXPECT_GT(n_contacts, 4) << "the catheter must press the bend";
    double worst = 0.0;
    for (double ki : k) worst = std::max(worst, ki / k_el);
    return worst;
  };
  const double by_length = worst_ratio(true);
  const double fixed = worst_ratio(false);
  std::printf(
      "largest wall stiffness of a capsule / its element's: by rod length %.3f, fixed "
      "K/2 per contact %.3f\n",
      by_length, fixed);
  EXPECT_LE(by_length, 1.05);
  EXPECT_GT(fixed, 1.5);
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

// A chain longer than the XML parser's nesting limit (100 elements) is split into included files
// and still compiles to one body tree: 120 capsules, the tip at the chain length from the driver.
TEST(ReferenceChain, LongChainCompilesThroughIncludedFiles) {
  const Model m = bend_model("paper-catheter");
  ReferenceOptions opt;
  opt.n_segments = 120;
  opt.with_wall = false;
  opt.chain_length = 0.12;
  ReferenceSim sim(m, opt, opt.chain_length, 0.05);
  EXPECT_EQ(sim.n_segments(), 120);
  EXPECT_NE(sim.mjcf().find("<include file=\"chain_80.xml\"/>"), std::string::npos);
  const std::vector<Vec3> c = sim.capsule_centres();
  ASSERT_EQ(c.size(), 120u);
  // straight along the access direction, tip advanced by the initial insertion (1e-9 m)
  const Vec3 dir = m.spec.access.direction.normalized();
  const Vec3 tip_expected = m.spec.access.point + 0.05 * dir;
  EXPECT_LT((sim.tip_position() - tip_expected).norm(), 1e-9);
  EXPECT_NEAR((c[119] - c[0]).dot(dir), 0.12 * 119.0 / 120.0, 1e-9);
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
  opt.n_segments = 401;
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

// The two engines agree on the wall force (docs/reference-engine.md "Agreement between the
// engines"): a fast push through the bend, mean f_collision over the contact phase within 10 %
// of ours (measured: -1.6 %). The same reference with twice the wall modulus reads well above
// ours (in this phantom a stiffer wall pushes back harder), which shows the check can fail.
TEST(ReferenceAgreement, BendCollisionForceMatchesOurEngine) {
  const Model m = bend_model("paper-catheter");
  const Trajectory traj = make_constant_speed(0.02, 4.0);  // 8 cm: through the bend
  auto mean_in_contact = [](const std::vector<StepReport>& r, double t_from) {
    double sum = 0.0;
    long n = 0;
    for (const StepReport& s : r)
      if (s.t >= t_from) {
        sum += s.f_collision;
        ++n;
      }
    return n > 0 ? sum / static_cast<double>(n) : 0.0;
  };
  const std::vector<StepReport> ours = simulate(m, traj);
  double t_contact = -1.0;
  for (const StepReport& s : ours)
    if (s.contacts > 0 && t_contact < 0.0) t_contact = s.t;
  ASSERT_GT(t_contact, 0.0) << "our rod never touched the bend";
  const double t_from = t_contact + 0.5;
  ReferenceOptions opt;
  opt.n_segments = 24;
  const double ref = mean_in_contact(run_reference(m, traj, opt), t_from);
  ModelSpec stiff_spec = m.spec;
  stiff_spec.forces.collision.wall_modulus *= 2.0;
  const double ref_stiff =
      mean_in_contact(run_reference(build_model(stiff_spec), traj, opt), t_from);
  const double o = mean_in_contact(ours, t_from);
  std::printf(
      "mean f_collision from t = %.2f s: ours %.4f N, reference %.4f N, reference with twice "
      "the wall modulus %.4f N\n",
      t_from, o, ref, ref_stiff);
  EXPECT_NEAR(ref, o, 0.10 * o);
  EXPECT_GT(ref_stiff, 1.10 * o);
}

// Pulling back through the sheath is smooth. The catheter is pushed 6 cm into the bend (the
// tip presses the outlet's wall, so the clamp carries a moment) and pulled back 8 mm, past two
// capsule joints re-entering the sheath. While pulled at constant speed the hand's force and
// the wall force change smoothly: no sample lies further than 5 mN (f_proximal's agreement
// target between the engines, docs/reference-engine.md) from the median of the 50 ms around it.
// Snapping a re-entering joint straight at once (the earlier clamp) shows spikes of ~10^2 mN
// (measured), which shows the check can fail.
TEST(ReferenceChain, PullingBackThroughTheSheathHasNoSpikes) {
  const Model m = bend_model("paper-catheter");
  const double q_top = 0.06;     // [m]
  const double v_pull = 0.004;   // [m/s], the push-pull trajectory's
  const double pull_time = 2.0;  // [s]
  const int half_window = 25;    // samples either side of the median
  const double bound = 5.0e-3;   // [N]
  struct Spikes {
    double proximal = 0.0, collision = 0.0;  // [N] largest |sample - running median|
    int reentries = 0;
  };
  auto spikes = [&](bool ease) {
    ReferenceOptions opt;
    opt.n_segments = 20;
    opt.ease_reentry = ease;
    ReferenceSim sim(m, opt, q_top, 0.0);
    const int n_push = 2000, n_hold = 300;
    for (int i = 1; i <= n_push; ++i) sim.step(DeviceInput{q_top * i / n_push, 0.0});
    for (int i = 0; i < n_hold; ++i) sim.step(DeviceInput{q_top, 0.0});
    const auto n_pull = static_cast<int>(std::lround(pull_time / m.spec.dt));
    std::vector<double> fp, fc;
    for (int i = 1; i <= n_pull; ++i) {
      const StepReport r = sim.step(DeviceInput{q_top - v_pull * i * m.spec.dt, 0.0});
      fp.push_back(r.f_proximal);
      fc.push_back(r.f_collision);
      EXPECT_GT(r.contacts, 0) << "the catheter must keep pressing the bend, pull step " << i;
    }
    auto worst = [&](const std::vector<double>& f) {
      double w = 0.0;
      // skip the first 0.2 s: the turn from hold to pull
      for (std::size_t i = 200; i + half_window < f.size(); ++i) {
        std::vector<double> win(f.begin() + static_cast<std::ptrdiff_t>(i - half_window),
                                f.begin() + static_cast<std::ptrdiff_t>(i + half_window + 1));
        std::nth_element(win.begin(), win.begin() + half_window, win.end());
        w = std::max(w, std::abs(f[i] - win[static_cast<std::size_t>(half_window)]));
      }
      return w;
    };
    Spikes out;
    out.proximal = worst(fp);
    out.collision = worst(fc);
    out.reentries = static_cast<int>(v_pull * pull_time / sim.segment_length());
    return out;
  };
  const Spikes eased = spikes(true);
  const Spikes snapped = spikes(false);
  std::printf(
      "largest step from the 50 ms median while pulling back (%d joints re-enter): eased "
      "f_proximal %.2f mN, f_collision %.2f mN; snapped %.2f mN, %.2f mN\n",
      eased.reentries, 1e3 * eased.proximal, 1e3 * eased.collision, 1e3 * snapped.proximal,
      1e3 * snapped.collision);
  EXPECT_GE(eased.reentries, 2);
  EXPECT_LE(eased.proximal, bound);
  EXPECT_LE(eased.collision, bound);
  EXPECT_GT(snapped.proximal, 2.0 * bound);
  EXPECT_GT(snapped.collision, 2.0 * bound);
}

// The fast solver settings give the same trace. The default reference solves its constraints by
// conjugate gradient and applies joint damping explicitly; MuJoCo's Newton solver with its
// implicit Euler damping costs 2.5x more per step at 120 capsules (docs/reference-engine.md
// "Cost of a step"). Both minimize the same problem to 1e-10, and the explicit damping differs
// by h c / m ~ 0.02 of a small force, so a push through the bend into the outlet's wall must give
// the same forces: means within 0.5 % and mean |difference| within 1 % of the mean, for
// f_collision, f_friction and f_proximal (the bounds the convergence study needs, well under its
// 30 -> 60 capsule differences of 3-6 %). A conjugate gradient stopped after 1 iteration shows
// that the comparison can fail (measured: see the printout).
TEST(ReferenceSolver, ConjugateGradientAndExplicitDampingMatchNewton) {
  const Model m = bend_model("paper-catheter");
  const Trajectory traj = make_constant_speed(0.02, 4.0);  // 8 cm: into the outlet's wall
  auto run = [&](bool newton, bool implicit, int iterations) {
    ReferenceOptions opt;
    opt.n_segments = 20;
    opt.newton_solver = newton;
    opt.implicit_damping = implicit;
    opt.solver_iterations = iterations;
    return run_reference(m, traj, opt);
  };
  const std::vector<StepReport> ref = run(true, true, 200);
  const std::vector<StepReport> fast = run(false, false, 200);
  const std::vector<StepReport> crude = run(false, false, 1);
  ASSERT_EQ(ref.size(), fast.size());
  ASSERT_EQ(ref.size(), crude.size());
  struct Diff {
    double mean_ref = 0.0, mean_rel = 0.0, abs_rel = 0.0;  // [N], share, share
  };
  // over the second half (in contact): the means' relative difference and mean |difference|
  auto diff = [&](const std::vector<StepReport>& b, double StepReport::*f) {
    double sa = 0.0, sb = 0.0, sd = 0.0;
    const std::size_t from = ref.size() / 2;
    for (std::size_t i = from; i < ref.size(); ++i) {
      sa += ref[i].*f;
      sb += b[i].*f;
      sd += std::abs(ref[i].*f - b[i].*f);
    }
    Diff d;
    d.mean_ref = sa / static_cast<double>(ref.size() - from);
    d.mean_rel = std::abs(sb - sa) / std::abs(sa);
    d.abs_rel = sd / std::abs(sa);
    return d;
  };
  double worst_crude = 0.0;
  for (auto [name, f] : {std::pair{"f_collision", &StepReport::f_collision},
                         std::pair{"f_friction", &StepReport::f_friction},
                         std::pair{"f_proximal", &StepReport::f_proximal}}) {
    const Diff d = diff(fast, f);
    const Diff c = diff(crude, f);
    std::printf(
        "%s: Newton mean %.2f mN; CG + explicit damping: mean %.3f %%, mean |diff| %.3f %%; "
        "CG 1 iteration: %.2f %%, %.2f %%\n",
        name, 1e3 * d.mean_ref, 100.0 * d.mean_rel, 100.0 * d.abs_rel, 100.0 * c.mean_rel,
        100.0 * c.abs_rel);
    EXPECT_GT(d.mean_ref, 1.0e-3) << name << " must be in contact";
    EXPECT_LE(d.mean_rel, 0.005) << name;
    EXPECT_LE(d.abs_rel, 0.01) << name;
    worst_crude = std::max(worst_crude, c.abs_rel);
  }
  EXPECT_GT(worst_crude, 0.01) << "a 1-iteration solve must differ by more than the bound";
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
