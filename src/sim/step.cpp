// One step of the instrument dynamics: a discrete elastic rod with a material frame, integrated
// by linearly implicit (backward) Euler, with the wall contact, friction, blood-flow and viscous
// forces of the paper treated inside the same linear solve. docs/physics.md derives every term.
//
// The step reads as named stages, in the order MuJoCo's mj_step runs its own (input, positions,
// collision, forces, assembly, solve, integrate, report):
//   accept_input -> place_sheath -> query_lumen -> calc_wall_forces -> calc_flow_forces ->
//   calc_elastic_forces -> assemble_system -> solve_positions -> integrate_positions ->
//   transport_frames -> solve_twist -> report_forces -> guard_non_finite
// Each force stage calls the kernels of angioforce/forces (tested in tests/forces) for the
// element laws; the stages only map them onto nodes and linearize them for the implicit solve.
#include <algorithm>
#include <cmath>

#include "angioforce/forces/forces.hpp"
#include "angioforce/sim/model.hpp"
#include "band_solver.hpp"
#include "sim_internal.hpp"

namespace af {
namespace detail {

int first_free_node(const Model& m, double insertion) noexcept {
  // node i is free once it is kFreeFraction of its distal edge past the access point; the
  // distance past it, q - u_i, grows with i, so the free nodes are a suffix [k, n)
  const int n = m.n_nodes;
  auto is_free = [&](int i) {
    const double edge = m.edge_len[std::min(i, n - 2)];
    return insertion - m.u[i] >= kFreeFraction * edge;
  };
  int lo = 0, hi = n;  // first free in [lo, hi]
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (is_free(mid)) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  // keep at least two nodes in the sheath
  return std::clamp(lo, 2, n);
}

void place_in_sheath(const Model& m, State& s, double insertion, double rotation) noexcept {
  const Vec3& p = m.spec.access.point;
  const Vec3& d = m.spec.access.direction;
  for (int i = 0; i < m.n_nodes; ++i) {
    s.x[i] = p + (insertion - material_from_tip(m, i)) * d;
    s.v[i].setZero();
    s.hints[i] = -1;
    s.contact[i] = NodeContact{};
  }
  std::fill(s.twist.begin(), s.twist.end(), rotation);
  std::fill(s.twist_rate.begin(), s.twist_rate.end(), 0.0);
  std::fill(s.ref_dir.begin(), s.ref_dir.end(), any_orthogonal(d));
  std::fill(s.hints_mid.begin(), s.hints_mid.end(), -1);
  s.input = DeviceInput{insertion, rotation};
}

namespace {

// add a 3x3 block to the block band: a diagonal block at node bi, or the coupling (e + 1, e)
inline void add_diag_block(const BlockBand& a, int bi, const Mat3& blk) noexcept { a.d(bi) += blk; }
inline void add_offdiag_block(const BlockBand& a, int e, const Mat3& blk) noexcept {
  a.b(e) += blk;
}
inline void add_diag_scalar(const BlockBand& a, int bi, double v) noexcept {
  a.d(bi).diagonal().array() += v;
}
inline Vec3 get3(const std::vector<double>& v, int i) noexcept {
  return {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
}
inline void set3(std::vector<double>& v, int i, const Vec3& x) noexcept {
  v[3 * i] = x.x();
  v[3 * i + 1] = x.y();
  v[3 * i + 2] = x.z();
}

// Rotation taking unit t1 to unit t2 about t1 x t2 (parallel transport), applied to v.
inline Vec3 transport(const Vec3& t1, const Vec3& t2, const Vec3& v) noexcept {
  const Vec3 k = t1.cross(t2);
  const double c = t1.dot(t2);
  if (c <= -1.0 + 1e-12) return v;  // antiparallel: no unique transport (never in a step)
  return c * v + k.cross(v) + (k.dot(v) / (1.0 + c)) * k;
}

// Material director d1 of edge e: the reference director turned by the twist about the tangent.
inline Vec3 material_d1(const State& s, const Vec3& t, int e) noexcept {
  const Vec3& a = s.ref_dir[e];
  return std::cos(s.twist[e]) * a + std::sin(s.twist[e]) * t.cross(a);
}

// Everything the stages share within one step.
struct StepCtx {
  StepCtx(const Model& model, State& state, Workspace& work) noexcept
      : m(model), s(state), w(work), n(model.n_nodes), dt(model.spec.dt) {}
  const Model& m;
  State& s;
  Workspace& w;
  StepReport rep;
  DeviceInput in;
  int n = 0;
  int k = 0;        // first free node
  int kq = 0;       // first node queried against the lumen
  double q = 0.0;   // [m] insertion
  double l0 = 0.0;  // [m] distance of the first free node past the access point
  double dt = 0.0;  // [s]
  bool ok = true;
};

// One bending joint of the free chain. Joint j = -1 is the virtual node at the access point
// (incoming direction d, outgoing to node k); joint j >= k is node j. Its curvature vector
// c = sum_p coef[p] x_{node[p]} + cst is linear in the positions (docs/physics.md §1).
struct Joint {
  int node[3] = {-1, -1, -1};  // -1: no node (the fixed access point)
  double coef[3] = {0.0, 0.0, 0.0};
  Vec3 cst = Vec3::Zero();
  double weight = 0.0;  // [N m] EI over the joint's cell length
  double cell = 0.0;    // [m] that cell length
  int edge_in = 0;      // edges whose frames carry the rest curvature
  int edge_out = 0;
};

Joint make_joint(const StepCtx& c, int j) noexcept {
  const Model& m = c.m;
  const Vec3& p = m.spec.access.point;
  const Vec3& d = m.spec.access.direction;
  Joint jt;
  if (j < 0) {
    // c_P = (x_k - P)/l0 - d
    jt.node[0] = c.k;
    jt.coef[0] = 1.0 / c.l0;
    jt.cst = -p / c.l0 - d;
    jt.cell = 0.5 * c.l0;
    jt.weight = m.ei[c.k - 1] / jt.cell;
    jt.edge_in = c.k - 2;
    jt.edge_out = c.k - 1;
    return jt;
  }
  const double hi = m.edge_len[j];
  if (j == c.k) {
    // c_k = (x_{k+1} - x_k)/h_k - (x_k - P)/l0
    jt.node[0] = j;
    jt.coef[0] = -1.0 / hi - 1.0 / c.l0;
    jt.node[1] = j + 1;
    jt.coef[1] = 1.0 / hi;
    jt.cst = p / c.l0;
    jt.cell = 0.5 * (c.l0 + hi);
    jt.weight = m.ei[j] / jt.cell;
  } else {
    // interior: the model's stencil (the same 1/h and EI/cell, computed once)
    const double hm = m.edge_len[j - 1];
    jt.node[0] = j - 1;
    jt.coef[0] = m.inv_edge_len[j - 1];
    jt.node[1] = j;
    jt.coef[1] = -m.inv_edge_len[j - 1] - m.inv_edge_len[j];
    jt.node[2] = j + 1;
    jt.coef[2] = m.inv_edge_len[j];
    jt.cell = 0.5 * (hm + hi);
    jt.weight = m.joint_weight[j];
  }
  jt.edge_in = j - 1;
  jt.edge_out = j;
  return jt;
}

inline Vec3 joint_curvature(const Joint& jt, const std::vector<Vec3>& x) noexcept {
  Vec3 cv = jt.cst;
  for (int p = 0; p < 3; ++p)
    if (jt.node[p] >= 0) cv += jt.coef[p] * x[jt.node[p]];
  return cv;
}

// rest turning angle of a joint: the rest curvature integrated over the joint's cell; the two
// joints at the access point have cells that move with the insertion
inline double joint_rest_turn(const StepCtx& c, const Joint& jt, int j) noexcept {
  const Model& m = c.m;
  if (!m.shaped) return 0.0;
  constexpr int kSamples = 8;
  const InstrumentParams& ip = m.spec.instrument;
  if (j < 0) return ip.rest_turn(c.q - jt.cell, c.q, kSamples);
  if (j == c.k) return ip.rest_turn(m.u[j] - 0.5 * m.edge_len[j], m.u[j] + 0.5 * c.l0, kSamples);
  return m.rest_turn[j];
}

// rest curvature vector of a joint in the world: 2 sin(theta/2) along the mean material d1 of
// its two edges, orthogonal to the joint's bisector tangent
inline Vec3 joint_rest_vector(const StepCtx& c, const Joint& jt, int j, const Vec3& t_in,
                              const Vec3& t_out) noexcept {
  const double turn = joint_rest_turn(c, jt, j);
  if (turn == 0.0) return Vec3::Zero();
  Vec3 tb = t_in + t_out;
  const double nb = tb.norm();
  if (!(nb > 1e-12)) return Vec3::Zero();
  tb /= nb;
  Vec3 d1 = material_d1(c.s, t_in, jt.edge_in) + material_d1(c.s, t_out, jt.edge_out);
  d1 -= d1.dot(tb) * tb;
  const double nd = d1.norm();
  if (!(nd > 1e-12)) return Vec3::Zero();
  return (2.0 * std::sin(0.5 * turn) / nd) * d1;
}

// unit tangent of the incoming / outgoing side of joint j, from positions x and their unit
// edge tangents t (w.tangent, which holds them for the positions being used)
inline void joint_tangents(const StepCtx& c, int j, const std::vector<Vec3>& x,
                           const std::vector<Vec3>& t, Vec3& t_in, Vec3& t_out) noexcept {
  const Vec3& p = c.m.spec.access.point;
  const Vec3& d = c.m.spec.access.direction;
  if (j < 0) {
    t_in = d;
    t_out = (x[c.k] - p).normalized();
  } else if (j == c.k) {
    t_in = (x[j] - p).normalized();
    t_out = t[j];
  } else {
    t_in = t[j - 1];
    t_out = t[j];
  }
}

// ---------------------------------------------------------------------------------------------
// stages

// accept the input, or keep the last one when it is not finite or out of range
void accept_input(StepCtx& c, const DeviceInput& input) noexcept {
  c.in = input;
  const double q_max = c.m.u[2];
  if (!std::isfinite(c.in.insertion) || !std::isfinite(c.in.rotation) || c.in.insertion < 0.0 ||
      c.in.insertion > q_max) {
    c.rep.events |= kEventInputRejected;
    c.in = c.s.input;
  }
  c.q = c.in.insertion;
}

// sheath: which nodes are free, the prescribed motion of the others, immersed cell lengths
void place_sheath(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  const int n = c.n;
  const Vec3& p = m.spec.access.point;
  const Vec3& d = m.spec.access.direction;
  c.k = first_free_node(m, c.q);
  c.l0 = c.k < n ? c.q - m.u[c.k] : 0.0;
  for (int i = 0; i < n; ++i) {
    const Vec3 dxi = i < c.k ? Vec3(p + (c.q - m.u[i]) * d - c.s.x[i]) : Vec3::Zero();
    set3(w.dx, i, dxi);
  }
  // immersed length of each node's cell (material coordinate from the tip), clipped at q
  c.kq = n;
  for (int i = 0; i < n; ++i) {
    const double lo = m.u[i] - (i + 1 < n ? 0.5 * m.edge_len[i] : 0.0);
    const double hi = std::min(m.u[i] + (i > 0 ? 0.5 * m.edge_len[i - 1] : 0.0), c.q);
    w.immersed[i] = std::max(0.0, hi - lo);
    if (w.immersed[i] > 0.0 && c.kq == n) c.kq = i;
  }
  c.kq = std::min(c.kq, std::max(0, c.k - 1));
  // unit edge tangents at the start of the step (frames, friction)
  for (int e = 0; e + 1 < n; ++e) {
    const Vec3 dv = c.s.x[e + 1] - c.s.x[e];
    const double l = dv.norm();
    w.tangent[e] = l > 0.0 ? Vec3(dv / l) : d;
    w.edge_l[e] = l;
  }
}

// ask the lumen about every node that is (partly) inside the body: one call for all
void query_lumen(StepCtx& c) noexcept {
  const int kq = c.kq;
  const int cnt = c.n - kq;
  if (cnt <= 0) return;
  c.m.spec.lumen->query_batch(std::span<const Vec3>(c.s.x.data() + kq, cnt),
                              std::span<LumenSample>(c.w.samples.data() + kq, cnt),
                              std::span<std::int32_t>(c.s.hints.data() + kq, cnt));
  // and the midpoints of the edges between free nodes that may touch the wall: the clearance
  // changes by at most the distance moved, so a midpoint half an edge away is clear when a node
  // is clear by more than that (with a margin of 1.5 for lumens that are not exact distances)
  Workspace& w = c.w;
  int mc = 0;
  for (int e = c.k; e + 1 < c.n; ++e) {
    const double rm = std::max(c.m.radius[e], c.m.radius[e + 1]);
    const double margin = std::max(w.samples[e].clearance, w.samples[e + 1].clearance) - rm;
    w.samples_mid[e].clearance = 1e30;  // clear unless queried
    if (margin > 0.75 * c.m.edge_len[e]) continue;
    w.mid_list[mc] = e;
    w.mid_q[mc] = 0.5 * (c.s.x[e] + c.s.x[e + 1]);
    w.mid_h[mc] = c.s.hints_mid[e];
    ++mc;
  }
  if (mc == 0) return;
  c.m.spec.lumen->query_batch(std::span<const Vec3>(w.mid_q.data(), mc),
                              std::span<LumenSample>(w.mid_s.data(), mc),
                              std::span<std::int32_t>(w.mid_h.data(), mc));
  for (int j = 0; j < mc; ++j) {
    const int e = w.mid_list[j];
    w.samples_mid[e] = w.mid_s[j];
    c.s.hints_mid[e] = w.mid_h[j];
  }
}

// One contact element (paper eq. 1-3) covering rod length `len` [m] of outer radius r with
// mass `mass` [kg], moving at v with surface spin omega [rad/s]; writes its linearization.
struct Element {
  double k = 0.0;   // [N/m] implicit stiffness
  double d = 0.0;   // [N s/m] damping D
  double f0 = 0.0;  // [N] spring part at the start of the step
  double cf = 0.0;  // [N s/m] friction coefficient
  bool excessive = false;
};

constexpr double kDampingOnset = 50e-6;  // [m] deformation over which the contact damper engages
constexpr double kSixth = 1.0 / 6.0;     // Simpson's weights (a product, not a division per node)

Element calc_element(const ForceParams& fp, const LumenSample& ls, double r, double len,
                     double stiff_len, double mass, const Vec3& v, double omega) noexcept {
  Element el;
  const double dX = r - ls.clearance;
  if (!(dX > 0.0) || !(len > 0.0)) return el;
  if (ls.contact_stiffness > 0.0) {
    // another device's wall (coaxial sets, docs/physics.md §8): a linear wall of the given
    // stiffness per length, friction mu_device against the sliding relative to that wall
    el.k = ls.contact_stiffness * len;
    el.f0 = calc_collision_force(dX, 0.0, el.k, 0.0);
    el.d = fp.collision.damping_ratio * 2.0 * std::sqrt(el.k * mass);
    if (dX < kDampingOnset) el.d *= dX * (1.0 / kDampingOnset);
    const Vec3 vr = v - ls.wall_velocity;
    const Vec3 vt = vr - vr.dot(ls.n_wall) * ls.n_wall;
    const double v0 = fp.friction.stick_velocity;
    const double ve = std::sqrt(vt.squaredNorm() + (r * omega) * (r * omega) + v0 * v0);
    const double mu = ls.contact_mu >= 0.0 ? ls.contact_mu : fp.friction.mu;
    el.cf = calc_friction_force(mu, el.f0, ve, 0.0) / ve;
    return el;
  }
  // one paper element covers the rod length 2r whose footprint is S = pi r^2: an element of
  // length len carries K len / (2r) (docs/physics.md §3)
  const double k_wall =
      calc_wall_stiffness(fp.collision.wall_modulus, kPi * r * r, ls.wall_thickness) * len /
      (2.0 * r);
  // spring part of eq. (1) at the start of the step; beyond max_deformation the wall is stiff
  el.k = k_wall;
  if (dX <= fp.collision.max_deformation) {
    el.f0 = calc_collision_force(dX, 0.0, k_wall, 0.0);
  } else {
    // the stiff wall is a limit, not the paper's law: a node holds it over its whole cell
    const double k_stiff = fp.collision.stiff_wall_stiffness * stiff_len;
    el.f0 = calc_collision_force(fp.collision.max_deformation, 0.0, k_wall, 0.0) +
            calc_collision_force(dX - fp.collision.max_deformation, 0.0, k_stiff, 0.0);
    el.k = k_stiff;
    el.excessive = true;
  }
  el.d = fp.collision.damping_ratio * 2.0 * std::sqrt(el.k * mass);
  // the damper engages over the first kDampingOnset of deformation: switched on whole, it
  // would add D dX/dt in one step each time an element reaches the wall, i.e. at every node
  // passage of a rod sliding along it (docs/physics.md §3)
  if (dX < kDampingOnset) el.d *= dX * (1.0 / kDampingOnset);
  // friction (eq. 3) against the surface sliding (axial, lateral, rotational), as the viscous
  // coefficient mu F_c / sqrt(s^2 + v0^2): the kernel's Coulomb value at speed sqrt(s^2+v0^2)
  const Vec3 v_t = v - v.dot(ls.n_wall) * ls.n_wall;
  const double v0 = fp.friction.stick_velocity;
  const double v_eff = std::sqrt(v_t.squaredNorm() + (r * omega) * (r * omega) + v0 * v0);
  if (v_eff > 0.0) el.cf = calc_friction_force(fp.friction.mu, el.f0, v_eff, 0.0) / v_eff;
  return el;
}

// the share of contact damping and friction that a moving wall adds to the right-hand side:
// the matrix holds them on the rod's own velocity, the wall's velocity enters here
inline Vec3 moving_wall_force(const Element& el, const LumenSample& ls) noexcept {
  const Vec3& nn = ls.n_wall;
  const Vec3& vw = ls.wall_velocity;
  const double vn = nn.dot(vw);
  return el.d * vn * nn + el.cf * (vw - vn * nn);
}

// contact of the free rod: collision (paper eq. 1-2) and friction (eq. 3), linearized. The
// wall energy along the rod is integrated by Simpson's rule on every edge between free nodes
// (weights h/6 at the nodes, 4h/6 at the midpoint), so that a rod sliding over a curved wall
// feels no ripple at the node passage (docs/physics.md §3)
void calc_wall_forces(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  const State& s = c.s;
  const ForceParams& fp = m.spec.forces;
  const int n = c.n;
  for (int i = 0; i < n; ++i) {
    w.f[i] = s.f_applied[i] + Vec3(0.0, 0.0, -m.spec.gravity * m.mass[i]);
    w.contact_k[i] = 0.0;
    w.contact_d[i] = 0.0;
    w.contact_f0[i] = 0.0;
    w.friction_c[i] = 0.0;
  }
  for (int e = 0; e + 1 < n; ++e) {
    w.mid_k[e] = 0.0;
    w.mid_d[e] = 0.0;
    w.mid_f0[e] = 0.0;
    w.mid_cf[e] = 0.0;
  }
  auto rate = [&](int i) {
    return 0.5 * (s.twist_rate[std::max(0, i - 1)] + s.twist_rate[std::min(n - 2, i)]);
  };
  for (int i = c.k; i < n; ++i) {
    // the node's share: h/6 of each free edge; the first free node also half of its edge to
    // the sheath (trapezoid: that edge has no midpoint element)
    double len = (i + 1 < n ? m.edge_len[i] * kSixth : 0.0);
    len += (i > c.k ? m.edge_len[i - 1] * kSixth : 0.5 * m.edge_len[i - 1]);
    const double cell = 0.5 * ((i + 1 < n ? m.edge_len[i] : m.edge_len[i - 1]) +
                               (i > 0 ? m.edge_len[i - 1] : m.edge_len[i]));
    const double l_c =
        (i == n - 1) ? 0.5 * m.edge_len[n - 2] : 0.5 * (m.edge_len[i - 1] + m.edge_len[i]);
    const Element el = calc_element(fp, w.samples[i], m.radius[i], len, l_c, m.mass[i] * len / cell,
                                    s.v[i], rate(i));
    if (el.k <= 0.0) continue;
    if (el.excessive) c.rep.events |= kEventExcessiveDeformation;
    w.contact_n[i] = w.samples[i].n_wall;
    w.contact_k[i] = el.k;
    w.contact_d[i] = el.d;
    w.contact_f0[i] = el.f0;
    w.friction_c[i] = el.cf;
    w.f[i] += el.f0 * w.samples[i].n_wall;
    if (w.samples[i].contact_stiffness > 0.0) w.f[i] += moving_wall_force(el, w.samples[i]);
  }
  for (int e = c.k; e + 1 < n; ++e) {
    const double len = 4.0 * m.edge_len[e] * kSixth;
    const double r = 0.5 * (m.radius[e] + m.radius[e + 1]);
    const double mass = 0.5 * (m.mass[e] + m.mass[e + 1]) * len / m.edge_len[e];
    const Element el = calc_element(fp, w.samples_mid[e], r, len, len, mass,
                                    0.5 * (s.v[e] + s.v[e + 1]), s.twist_rate[e]);
    if (el.k <= 0.0) continue;
    if (el.excessive) c.rep.events |= kEventExcessiveDeformation;
    w.mid_n[e] = w.samples_mid[e].n_wall;
    w.mid_k[e] = el.k;
    w.mid_d[e] = el.d;
    w.mid_f0[e] = el.f0;
    w.mid_cf[e] = el.cf;
    Vec3 half = 0.5 * el.f0 * w.mid_n[e];
    if (w.samples_mid[e].contact_stiffness > 0.0)
      half += 0.5 * moving_wall_force(el, w.samples_mid[e]);
    w.f[e] += half;
    w.f[e + 1] += half;
  }
}

// blood flow (paper eq. 5-9) and viscous drag (eq. 10-11) on each immersed cell
void calc_flow_forces(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  const ForceParams& fp = m.spec.forces;
  for (int i = 0; i < c.n; ++i) {
    w.viscous_c[i] = 0.0;
    w.blood_v[i].setZero();
    w.blood_f[i] = 0.0;
  }
  for (int i = c.kq; i < c.n; ++i) {
    const double l = w.immersed[i];
    if (l <= 0.0) continue;
    const LumenSample& ls = w.samples[i];
    const double qf = std::abs(ls.flow_along_tangent);
    const Vec3 dir = ls.flow_along_tangent >= 0.0 ? ls.tangent : Vec3(-ls.tangent);
    const double fb = calc_blood_force(fp.blood.viscosity, l, ls.radius, qf, m.area[i]);
    w.blood_f[i] = fb;
    w.blood_dir[i] = dir;
    w.blood_v[i] = calc_mean_blood_velocity(qf, ls.radius, m.radius[i]) * dir;
    // Stokes drag is linear in the speed: its coefficient is the kernel at unit speed
    w.viscous_c[i] = calc_viscous_force(fp.viscous.stokes_k, fp.blood.viscosity, 1.0, l);
    if (m.spec.apply_flow_forces && i >= c.k) w.f[i] += fb * dir;
  }
}

// elastic forces of the free chain: stretching of every edge that touches a free node, and
// bending toward the rest curvature at the access-point joint and every free interior node
void calc_elastic_forces(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  const State& s = c.s;
  const int n = c.n;
  if (c.k >= n) return;
  const Vec3& d = m.spec.access.direction;
  // [m] this step's insertion times beta/dt: the Rayleigh share of the slide (below)
  const double slide = (c.q - s.input.insertion) * m.spec.stiffness_damping / c.dt;
  for (int e = c.k - 1; e + 1 < n; ++e) {
    const double l = w.edge_l[e];
    const Vec3 fs = m.edge_ea[e] * (l - m.edge_len[e]) * w.tangent[e];
    w.f[e] += fs;
    w.f[e + 1] -= fs;
  }
  for (int j = -1; j < n - 1; ++j) {
    if (j >= 0 && j < c.k) j = c.k;
    if (j >= n - 1) break;
    const Joint jt = make_joint(c, j);
    Vec3 rest = Vec3::Zero();
    if (m.shaped) {
      Vec3 t_in, t_out;
      joint_tangents(c, j, s.x, w.tangent, t_in, t_out);
      rest = joint_rest_vector(c, jt, j, t_in, t_out);
    }
    w.rest_c[j + 1] = rest;
    w.bend_w[j + 1] = jt.weight;
    // Rayleigh damping acts on the rate of the curvature. The matrix holds beta K dx/dt, which
    // counts the rod's slide along the sheath axis as bending at the two joints tied to the
    // fixed point P (their coefficients do not sum to zero); take that share back: the damping
    // is beta K (v - qdot d), so a rod sliding straight through P is not dragged by it
    double coef_sum = 0.0;
    for (int p = 0; p < 3; ++p)
      if (jt.node[p] >= 0) coef_sum += jt.coef[p];
    const Vec3 g = jt.weight * (joint_curvature(jt, s.x) - rest - slide * coef_sum * d);
    for (int p = 0; p < 3; ++p)
      if (jt.node[p] >= 0) w.f[jt.node[p]] -= jt.coef[p] * g;
  }
}

// assemble (M/dt^2 + C/dt + K) dx = M v/dt + f for the free rows
void assemble_system(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  const State& s = c.s;
  const int n = c.n;
  const double dt = c.dt;
  const int n0 = std::max(0, c.k - 1);
  // blocks from two nodes before the first free one on: the solve reads their coupling to it
  const int b0 = std::max(0, c.k - 2);
  const double inv_dt = 1.0 / dt, inv_dt2 = inv_dt * inv_dt;  // [1/s], [1/s^2]
  std::fill(w.band.begin() + static_cast<std::ptrdiff_t>(b0) * kBlockStride, w.band.end(), 0.0);
  const BlockBand a{w.band.data(), n};
  for (int i = n0; i < n; ++i) {
    add_diag_scalar(a, i, m.mass[i] * inv_dt2);
    if (i < c.k) continue;
    add_diag_scalar(a, i, (m.spec.mass_damping * m.mass[i] + w.viscous_c[i]) * inv_dt);
    if (w.contact_k[i] > 0.0) {
      const Vec3& nn = w.contact_n[i];
      const Mat3 nnt = nn * nn.transpose();
      const Mat3 blk = (w.contact_k[i] + w.contact_d[i] * inv_dt) * nnt +
                       (w.friction_c[i] * inv_dt) * (Mat3::Identity() - nnt);
      add_diag_block(a, i, blk);
    }
  }
  if (c.k >= n) return;
  // midpoint elements act on the mean of their two nodes: a quarter of the block on each pair
  for (int e = c.k; e + 1 < n; ++e) {
    if (w.mid_k[e] <= 0.0) continue;
    const Vec3& nn = w.mid_n[e];
    const Mat3 nnt = nn * nn.transpose();
    const Mat3 blk = 0.25 * ((w.mid_k[e] + w.mid_d[e] * inv_dt) * nnt +
                             (w.mid_cf[e] * inv_dt) * (Mat3::Identity() - nnt));
    add_diag_block(a, e, blk);
    add_diag_block(a, e + 1, blk);
    add_offdiag_block(a, e, blk);
  }
  for (int e = c.k - 1; e + 1 < n; ++e) {
    const double l = w.edge_l[e];
    const Vec3& t = w.tangent[e];
    const Mat3 tt = t * t.transpose();
    // geometric stiffness only when stretched, so the matrix stays positive definite
    const double ks = m.edge_ea[e];
    const Mat3 hs = ks * (tt + std::max(0.0, 1.0 - m.edge_len[e] / l) * (Mat3::Identity() - tt));
    add_diag_block(a, e, hs);
    add_diag_block(a, e + 1, hs);
    add_offdiag_block(a, e, -hs);
  }
  // bending: constant Hessian weight coef_p coef_q I, with Rayleigh damping beta K / dt; it
  // couples a node to the one two along only through this isotropic term (a diagonal block)
  const double damp = 1.0 + m.spec.stiffness_damping / dt;
  for (int j = -1; j < n - 1; ++j) {
    if (j >= 0 && j < c.k) j = c.k;
    if (j >= n - 1) break;
    const Joint jt = make_joint(c, j);
    const double kw = jt.weight * damp;
    for (int p = 0; p < 3; ++p) {
      if (jt.node[p] < 0) continue;
      for (int q = 0; q < 3; ++q) {
        if (jt.node[q] < 0 || jt.node[q] > jt.node[p]) continue;
        const double v = kw * jt.coef[p] * jt.coef[q];
        const int np = jt.node[p], nq = jt.node[q];
        if (np == nq) {
          add_diag_scalar(a, np, v);
        } else if (np == nq + 1) {
          a.b(nq).diagonal().array() += v;
        } else {
          a.c(nq).array() += v;
        }
      }
    }
  }
  for (int i = c.k; i < n; ++i) {
    const Vec3 b = (m.mass[i] * inv_dt) * s.v[i] + w.f[i] + w.viscous_c[i] * w.blood_v[i];
    set3(w.rhs, i, b);
  }
}

// eliminate the known sheath increments and solve the free block by block L D L^T
void solve_positions(StepCtx& c) noexcept {
  Workspace& w = c.w;
  const int n = c.n;
  const int k = c.k;
  const BlockBand a{w.band.data(), n};
  if (k >= n) return;
  // the free rows coupled to sheath nodes: node k to k - 1 (B) and k - 2 (c), node k + 1 to k - 1
  auto rhs = [&](int i) { return Eigen::Map<Vec3>(w.rhs.data() + 3 * i); };
  auto dx = [&](int i) { return Eigen::Map<const Vec3>(w.dx.data() + 3 * i); };
  if (k >= 1) rhs(k).noalias() -= a.b(k - 1) * dx(k - 1);
  if (k >= 2) rhs(k) -= a.c(k - 2).cwiseProduct(dx(k - 2));
  if (k >= 1 && k + 1 < n) rhs(k + 1) -= a.c(k - 1).cwiseProduct(dx(k - 1));
  const BlockBand af{a.node(k), n - k};
  c.ok = block_ldlt_factor_solve(af, w.rhs.data() + 3 * k);
  if (!c.ok) return;
  std::copy(w.rhs.begin() + 3 * k, w.rhs.end(), w.dx.begin() + 3 * k);
}

// update positions and velocities. The sheath's force on the rod follows from the momentum
// balance of the whole rod, since internal forces cancel: reaction = sum_i m (v_i^{n+1} -
// v_i^n)/dt - sum_i f_ext,i (as the implicit step applied them), split by the force's origin
void integrate_positions(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  State& s = c.s;
  const double dt = c.dt;
  const Vec3& d = m.spec.access.direction;
  const double inv_dt = 1.0 / dt;  // [1/s] (products instead of divisions per node)
  // parts[i]: the axial share of component i (collision, friction, blood, viscous); motion[i]:
  // of it, what vanishes when the rod is still (contact damping, friction, the drag of the
  // rod's own velocity; docs/physics.md "What the hand feels"); rest: inertia, mass damping,
  // gravity, applied forces
  std::array<double, kNumComponents> parts{}, motion{};
  double rest = 0.0;
  // one contact element: spring (start-of-step force plus the implicit increment K dt v_n),
  // damping D v_n, and regularized friction against the tangential velocity
  // (a device's wall moves at vw: damping and friction act on the velocity relative to it)
  auto contact = [&](const Vec3& nn, const Vec3& v, double f0, double k_dt, double damping,
                     double cf, const Vec3& vw) {
    const double vn = nn.dot(v);
    const Vec3 vr = v - vw;
    const double vrn = vn - nn.dot(vw);  // (== vn, bit for bit, at a vessel wall)
    parts[0] -= d.dot(f0 * nn - ((k_dt + damping) * vn - damping * nn.dot(vw)) * nn);
    motion[0] += damping * vrn * nn.dot(d);
    const double ff = d.dot(cf * (vr - vrn * nn));
    parts[1] += ff;
    motion[1] += ff;
  };
  for (int i = 0; i < c.n; ++i) {
    const Vec3 dxi = get3(w.dx, i);
    const Vec3 v_new = inv_dt * dxi;
    Vec3 inert = (m.mass[i] * inv_dt) * (v_new - s.v[i]) - s.f_applied[i] -
                 Vec3(0.0, 0.0, -m.spec.gravity * m.mass[i]);
    if (i >= c.k) {
      inert += m.spec.mass_damping * m.mass[i] * v_new;
      parts[3] += d.dot(w.viscous_c[i] * (v_new - w.blood_v[i]));
      motion[3] += d.dot(w.viscous_c[i] * v_new);
      if (m.spec.apply_flow_forces) parts[2] -= w.blood_f[i] * d.dot(w.blood_dir[i]);
      if (w.contact_k[i] > 0.0) {
        contact(w.contact_n[i], v_new, w.contact_f0[i], w.contact_k[i] * dt, w.contact_d[i],
                w.friction_c[i], w.samples[i].wall_velocity);
      }
    }
    rest += d.dot(inert);
    s.x[i] += dxi;
    s.v[i] = v_new;
  }
  for (int e = c.k; e + 1 < c.n; ++e) {
    if (w.mid_k[e] <= 0.0) continue;
    const Vec3 vm = 0.5 * (s.v[e] + s.v[e + 1]);  // already the new velocities
    contact(w.mid_n[e], vm, w.mid_f0[e], w.mid_k[e] * dt, w.mid_d[e], w.mid_cf[e],
            w.samples_mid[e].wall_velocity);
  }
  c.rep.proximal_parts = parts;
  c.rep.proximal_motion_parts = motion;
  c.rep.f_proximal = parts[0] + parts[1] + parts[2] + parts[3] + rest;
}

// atan2(y, x) for the small angles of the reference twist: for x > 0 and |y| <= x / 16 the odd
// series of atan(y / x) to z^13 (truncation below 1e-17 relative), else the library's atan2. The
// two differ by about an ulp; the series costs one division and seven multiply-adds
inline double small_angle_atan2(double y, double x) noexcept {
  if (!(x > 0.0) || !(std::abs(y) <= 0.0625 * x)) return std::atan2(y, x);
  const double z = y / x;
  const double z2 = z * z;
  const double p =
      -1.0 / 3.0 +
      z2 * (1.0 / 5.0 +
            z2 * (-1.0 / 7.0 + z2 * (1.0 / 9.0 + z2 * (-1.0 / 11.0 + z2 * (1.0 / 13.0)))));
  return z + z * z2 * p;
}

// time-parallel transport of every edge's reference director to its new tangent, then the
// reference twist between neighbouring edges (Bergou et al. 2010, docs/physics.md §1)
void transport_frames(StepCtx& c) noexcept {
  Workspace& w = c.w;
  State& s = c.s;
  const int ne = c.n - 1;
  const Vec3& d = c.m.spec.access.direction;
  // one pass: edge e's new tangent and director, then the reference twist at node e from edge
  // e - 1's (already new) ones; one reciprocal per normalization instead of three divisions
  w.ref_twist[0] = 0.0;
  for (int e = 0; e < ne; ++e) {
    const Vec3 dv = s.x[e + 1] - s.x[e];
    const double l = dv.norm();
    const Vec3 t = l > 0.0 ? Vec3((1.0 / l) * dv) : d;
    Vec3 a = transport(w.tangent[e], t, s.ref_dir[e]);
    a -= a.dot(t) * t;  // keep it exactly orthogonal and unit
    const double a2 = a.squaredNorm();
    Vec3 r;
    if (std::abs(a2 - 1.0) < 1e-8) {
      // a rotated unit vector: one Newton step of 1/sqrt(a2) from 1 restores the unit length to
      // rounding (what is left is of order (a2 - 1)^2), without a root or a division
      r = (1.5 - 0.5 * a2) * a;
    } else {
      const double na = std::sqrt(a2);
      r = na > 1e-12 ? Vec3((1.0 / na) * a) : any_orthogonal(t);
    }
    s.ref_dir[e] = r;
    w.tangent[e] = t;
    if (e == 0) continue;
    const Vec3 pa = transport(w.tangent[e - 1], t, s.ref_dir[e - 1]);
    w.ref_twist[e] = small_angle_atan2(pa.cross(r).dot(t), pa.dot(r));
  }
}

// twist: edge angles, implicit in the twist stiffness, the rotational friction and the rest-
// curvature coupling (tridiagonal); edges [0, k-1) lie in the sheath and turn with the hand
void solve_twist(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  State& s = c.s;
  const double dt = c.dt;
  const int n = c.n;
  const int ne = n - 1;
  const int ke = c.k - 1;
  const double beta = m.spec.stiffness_damping;
  const double inv_dt = 1.0 / dt, inv_dt2 = inv_dt * inv_dt;  // [1/s], [1/s^2]
  for (int e = 0; e < ne; ++e) w.dphi[e] = (e < ke) ? c.in.rotation - s.twist[e] : 0.0;
  const int nf = ne - ke;
  for (int f = 0; f < nf; ++f) {
    const int e = ke + f;
    const double jm = m.edge_inertia[e];
    // rotational friction torque coefficient r^2 c_f of the contact nodes at each end
    const double rm = 0.5 * (m.radius[e] + m.radius[e + 1]);
    const double cf = 0.5 * (m.radius[e] * m.radius[e] * w.friction_c[e] +
                             m.radius[e + 1] * m.radius[e + 1] * w.friction_c[e + 1]) +
                      rm * rm * w.mid_cf[e];
    double diag = jm * inv_dt2 + (m.spec.mass_damping * jm + cf) * inv_dt;
    double tau = jm * s.twist_rate[e] * inv_dt;
    if (e > 0) {
      // twist at node e: m_e = phi_e - phi_{e-1} + reference twist
      const double kt = m.node_gj[e];
      diag += kt * (1.0 + beta / dt);
      tau -= kt * (s.twist[e] - s.twist[e - 1] + w.ref_twist[e]);
      if (e - 1 < ke) tau += kt * (1.0 + beta / dt) * w.dphi[e - 1];
    }
    if (e + 1 < ne) {
      const double kt = m.node_gj[e + 1];
      diag += kt * (1.0 + beta / dt);
      tau += kt * (s.twist[e + 1] - s.twist[e] + w.ref_twist[e + 1]);
    }
    w.tdiag[f] = diag;
    w.tsub[f] = e + 1 < ne ? -m.node_gj[e + 1] * (1.0 + beta / dt) : 0.0;
    w.trhs[f] = tau;
  }
  // rest curvature turns with the material frame: generalized force w c . (T x c_rest) on the
  // mean angle of the joint's two edges, half to each, with its Gauss-Newton stiffness
  double q_sheath = 0.0;  // [N m] that force on the hand's edge
  if (m.shaped && c.k < n) {
    for (int j = -1; j < n - 1; ++j) {
      if (j >= 0 && j < c.k) j = c.k;
      if (j >= n - 1) break;
      const Joint jt = make_joint(c, j);
      Vec3 t_in, t_out;
      joint_tangents(c, j, s.x, w.tangent, t_in, t_out);
      const Vec3 rest = joint_rest_vector(c, jt, j, t_in, t_out);
      if (rest.squaredNorm() == 0.0) continue;
      const Vec3 tb = (t_in + t_out).normalized();
      const Vec3 cv = joint_curvature(jt, s.x);
      const double qj = jt.weight * cv.dot(tb.cross(rest));
      const double hj = 0.25 * jt.weight * std::max(0.0, cv.dot(rest));
      const int ea = jt.edge_in, eb = jt.edge_out;
      for (const int e : {ea, eb}) {
        if (e < ke) {
          q_sheath += 0.5 * qj;
          continue;
        }
        w.trhs[e - ke] += 0.5 * qj;
        w.tdiag[e - ke] += hj;
      }
      if (ea >= ke) {
        w.tsub[ea - ke] += hj;  // tsub holds A(f, f+1)
      } else if (eb >= ke) {
        w.trhs[eb - ke] -= hj * w.dphi[ea];
      }
    }
  }
  c.ok = c.ok &&
         tridiag_solve(std::span<double>(w.tdiag.data(), nf), std::span<double>(w.tsub.data(), nf),
                       std::span<double>(w.trhs.data(), nf));
  for (int f = 0; f < nf; ++f) w.dphi[ke + f] = w.trhs[f];
  for (int e = 0; e < ne; ++e) {
    s.twist[e] += w.dphi[e];
    s.twist_rate[e] = w.dphi[e] * inv_dt;
  }
  if (ke >= 1 && ke < ne) {
    const double kt = m.node_gj[ke];
    const double tw = s.twist[ke] - s.twist[ke - 1] + w.ref_twist[ke];
    c.rep.torque_proximal =
        -kt * tw - kt * beta * (s.twist_rate[ke] - s.twist_rate[ke - 1]) - q_sheath;
  }
}

// report the forces the implicit step applied (end-of-step values of eq. 1, 3, 8, 10)
void report_forces(StepCtx& c) noexcept {
  const Model& m = c.m;
  Workspace& w = c.w;
  State& s = c.s;
  const int n = c.n;
  const int ne = n - 1;
  const double dt = c.dt;
  const ForceParams& fp = m.spec.forces;
  const double inv_dt = 1.0 / dt;  // [1/s]
  StepReport& rep = c.rep;
  for (int i = 0; i < n; ++i) {
    NodeContact& nc = s.contact[i];
    nc = NodeContact{};
    if (i < c.k || w.contact_k[i] <= 0.0) continue;
    const Vec3& nn = w.contact_n[i];
    const double into_wall = -nn.dot(s.v[i]) * dt;
    const double dX = m.radius[i] - w.samples[i].clearance + into_wall;
    // eq. (1) as the implicit step applied it: the start-of-step spring (from the kernel, in
    // calc_wall_forces) plus its linear increment and the damper on the deformation rate
    const double fc = std::max(
        0.0, w.contact_f0[i] + w.contact_k[i] * into_wall + w.contact_d[i] * into_wall * inv_dt);
    const Vec3 vr = s.v[i] - w.samples[i].wall_velocity;  // a device's wall may move
    const Vec3 v_t = vr - vr.dot(nn) * nn;
    const double omega =
        0.5 * (s.twist_rate[std::max(0, i - 1)] + s.twist_rate[std::min(ne - 1, i)]);
    const double r = m.radius[i];
    const double speed = std::sqrt(v_t.squaredNorm() + (r * omega) * (r * omega));
    const double ff = w.friction_c[i] * speed;
    nc.deformation = dX;
    nc.normal_force = fc;
    nc.friction_force = ff;
    nc.n_wall = nn;
    rep.f_collision += fc;
    rep.f_friction += ff;
    rep.max_deformation = std::max(rep.max_deformation, dX);
    ++rep.contacts;
  }
  for (int e = c.k; e + 1 < n; ++e) {
    if (w.mid_k[e] <= 0.0) continue;
    const Vec3& nn = w.mid_n[e];
    const Vec3 vm = 0.5 * (s.v[e] + s.v[e + 1]);
    const double into_wall = -nn.dot(vm) * dt;
    const double rm = 0.5 * (m.radius[e] + m.radius[e + 1]);
    const double dX = rm - w.samples_mid[e].clearance + into_wall;
    const double fc =
        std::max(0.0, w.mid_f0[e] + w.mid_k[e] * into_wall + w.mid_d[e] * into_wall * inv_dt);
    const Vec3 vmr = vm - w.samples_mid[e].wall_velocity;
    const Vec3 v_t = vmr - vmr.dot(nn) * nn;
    const double om = s.twist_rate[e];
    const double ff = w.mid_cf[e] * std::sqrt(v_t.squaredNorm() + (rm * om) * (rm * om));
    // the per-node view shares the midpoint's element between its two nodes
    for (const int i : {e, e + 1}) {
      NodeContact& nc = s.contact[i];
      nc.normal_force += 0.5 * fc;
      nc.friction_force += 0.5 * ff;
      if (dX > nc.deformation) {
        nc.deformation = dX;
        nc.n_wall = nn;
      }
    }
    rep.f_collision += fc;
    rep.f_friction += ff;
    rep.max_deformation = std::max(rep.max_deformation, dX);
    ++rep.contacts;
  }
  for (int i = c.kq; i < n; ++i) {
    rep.f_blood += w.blood_f[i];
    if (w.viscous_c[i] > 0.0) {
      const double vrel = (s.v[i] - w.blood_v[i]).norm();
      rep.f_viscous +=
          calc_viscous_force(fp.viscous.stokes_k, fp.blood.viscosity, vrel, w.immersed[i]);
    }
  }
  rep.f_sum = rep.f_collision + rep.f_friction + rep.f_blood + rep.f_viscous;
  rep.f_fused = calc_fused_force(m.spec.fusion, rep.components());
  s.t = s.t_origin + static_cast<double>(s.n_steps + 1 - s.n_origin) * dt;  // no drift
  rep.t = s.t;
  rep.insertion = c.q;
  rep.rotation = c.in.rotation;
  rep.p_tip = s.x[n - 1];
  // the tip's material frame against the hand's frame carried to the tip by parallel transport
  // along the rod: the hand's rotation plus the elastic twist of the free length
  double ref_sum = 0.0;
  for (int j = 1; j < ne; ++j) ref_sum += w.ref_twist[j];
  rep.tip_rotation = s.twist[ne - 1] + ref_sum;
  rep.tip_branch = c.k < n ? w.samples[n - 1].branch_index : -1;
  s.input = c.in;
  ++s.n_steps;
}

// never let a non-finite state out: zero the forces, flag it, restart straight in the sheath
void guard_non_finite(StepCtx& c) noexcept {
  State& s = c.s;
  const int n = c.n;
  const StepReport& rep = c.rep;
  const double check = rep.f_sum + rep.f_proximal + rep.torque_proximal + rep.p_tip.sum() +
                       s.x[n / 2].sum() + s.twist[n - 2] + rep.tip_rotation;
  if (c.ok && std::isfinite(check)) return;
  const double t = s.t;
  place_in_sheath(c.m, s, c.q, c.in.rotation);
  s.t = t;
  StepReport z;
  z.t = t;
  z.insertion = c.q;
  z.rotation = c.in.rotation;
  z.p_tip = s.x[n - 1];
  z.tip_rotation = c.in.rotation;
  z.events = rep.events | kEventNonFinite;
  c.rep = z;
  ++s.n_faults;
}

}  // namespace
}  // namespace detail

double calc_node_wall_stiffness(const Model& m, double wall_thickness,
                                double cell_length) noexcept {
  const double r = m.spec.instrument.radius;
  return calc_wall_stiffness(m.spec.forces.collision.wall_modulus, m.contact_area, wall_thickness) *
         cell_length / (2.0 * r);
}

void step(const Model& m, State& s, Workspace& w, const DeviceInput& input) noexcept {
  detail::StepCtx c(m, s, w);
  detail::accept_input(c, input);
  detail::place_sheath(c);
  detail::query_lumen(c);
  detail::calc_wall_forces(c);
  detail::calc_flow_forces(c);
  detail::calc_elastic_forces(c);
  detail::assemble_system(c);
  detail::solve_positions(c);
  detail::integrate_positions(c);
  detail::transport_frames(c);
  detail::solve_twist(c);
  detail::report_forces(c);
  detail::guard_non_finite(c);
  s.report = c.rep;
}

namespace detail {

// the coaxial step (docs/physics.md §8) solves the free systems of several rods as one: the
// stages of `step` up to the assembly, then, once w.dx holds the increments, the rest
void step_before_solve(const Model& m, State& s, Workspace& w, const DeviceInput& input,
                       SplitStep& sp) noexcept {
  StepCtx c(m, s, w);
  accept_input(c, input);
  place_sheath(c);
  query_lumen(c);
  calc_wall_forces(c);
  calc_flow_forces(c);
  calc_elastic_forces(c);
  assemble_system(c);
  sp = SplitStep{c.rep, c.in, c.k, c.kq, c.q, c.l0, c.ok};
}

void step_after_solve(const Model& m, State& s, Workspace& w, const SplitStep& sp) noexcept {
  StepCtx c(m, s, w);
  c.rep = sp.rep;
  c.in = sp.in;
  c.k = sp.k;
  c.kq = sp.kq;
  c.q = sp.q;
  c.l0 = sp.l0;
  c.ok = sp.ok;
  integrate_positions(c);
  transport_frames(c);
  solve_twist(c);
  report_forces(c);
  guard_non_finite(c);
  s.report = c.rep;
}

}  // namespace detail

void feed_to(const Model& m, State& s, Workspace& w, const DeviceInput& target, double duration) {
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / m.spec.dt)));
  const DeviceInput start = s.input;
  for (int j = 1; j <= steps; ++j) {
    const double a = static_cast<double>(j) / steps;
    step(m, s, w,
         DeviceInput{start.insertion + a * (target.insertion - start.insertion),
                     start.rotation + a * (target.rotation - start.rotation)});
  }
}

}  // namespace af
