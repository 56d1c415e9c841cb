// One step of the instrument dynamics: a discrete elastic rod integrated by linearly implicit
// (backward) Euler, with the wall contact, friction, blood-flow and viscous forces of the paper
// treated inside the same linear solve. docs/physics.md derives every term.
#include <algorithm>
#include <cmath>

#include "angioforce/forces/forces.hpp"
#include "angioforce/sim/model.hpp"
#include "band_solver.hpp"
#include "sim_internal.hpp"

namespace af {
namespace detail {

int first_free_node(const Model& m, double insertion) noexcept {
  // node i is free when its distance from the tip u_i = (n-1-i) h is < insertion
  const double a = (m.n_nodes - 1) - insertion / m.h;
  int k = static_cast<int>(std::floor(a)) + 1;
  // keep at least two nodes in the sheath: they clamp position and tangent
  return std::clamp(k, 2, m.n_nodes);
}

void place_in_sheath(const Model& m, State& s, double insertion, double rotation) noexcept {
  const Vec3& p = m.spec.access.point;
  const Vec3& d = m.spec.access.direction;
  for (int i = 0; i < m.n_nodes; ++i) {
    s.x[i] = p + (insertion - material_from_tip(m, i)) * d;
    s.v[i].setZero();
    s.deformation[i] = 0.0;
    s.hints[i] = -1;
    s.contact[i] = NodeContact{};
  }
  std::fill(s.twist.begin(), s.twist.end(), rotation);
  std::fill(s.twist_rate.begin(), s.twist_rate.end(), 0.0);
  s.input = DeviceInput{insertion, rotation};
}

namespace {

// add a 3x3 block to the symmetric band: a diagonal block (lower triangle) at node bi, or the
// off-diagonal block (bi, bj), bi > bj, in full
inline void add_diag_block(const BandView& a, int bi, const Mat3& blk) noexcept {
  for (int r = 0; r < 3; ++r) {
    double* row = a.band + static_cast<std::ptrdiff_t>(3 * bi + r) * (a.kd + 1);
    for (int c = 0; c <= r; ++c) row[r - c] += blk(r, c);
  }
}
inline void add_offdiag_block(const BandView& a, int bi, int bj, const Mat3& blk) noexcept {
  const int off = 3 * (bi - bj);
  for (int r = 0; r < 3; ++r) {
    double* row = a.band + static_cast<std::ptrdiff_t>(3 * bi + r) * (a.kd + 1);
    for (int c = 0; c < 3; ++c) row[off + r - c] += blk(r, c);
  }
}

inline void add_diag_scalar(const BandView& a, int bi, double v) noexcept {
  for (int r = 0; r < 3; ++r) a.at(3 * bi + r, 3 * bi + r) += v;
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
  using detail::kBand;
  const int n = m.n_nodes;
  const double dt = m.spec.dt;
  const double h = m.h;
  const double r_inst = m.spec.instrument.radius;
  const Vec3& p_access = m.spec.access.point;
  const Vec3& d_access = m.spec.access.direction;
  const ForceParams& fp = m.spec.forces;
  StepReport rep;

  // accept the input, or keep the last one when it is not finite or out of range
  DeviceInput in = input;
  const double q_max = (n - 3) * h;
  if (!std::isfinite(in.insertion) || !std::isfinite(in.rotation) || in.insertion < 0.0 ||
      in.insertion > q_max) {
    rep.events |= kEventInputRejected;
    in = s.input;
  }
  const double q = in.insertion;
  const int k = detail::first_free_node(m, q);

  // prescribed motion of the nodes in the sheath
  for (int i = 0; i < n; ++i) {
    Vec3 dxi = Vec3::Zero();
    if (i < k) dxi = p_access + (q - detail::material_from_tip(m, i)) * d_access - s.x[i];
    w.dx[3 * i] = dxi.x();
    w.dx[3 * i + 1] = dxi.y();
    w.dx[3 * i + 2] = dxi.z();
  }

  // immersed length of each node's cell [u - h/2, u + h/2] (material coordinate from the tip)
  const double length = (n - 1) * h;
  for (int i = 0; i < n; ++i) {
    const double u = detail::material_from_tip(m, i);
    const double lo = std::max(0.0, u - 0.5 * h);
    const double hi = std::min(std::min(length, u + 0.5 * h), q);
    w.immersed[i] = std::max(0.0, hi - lo);
  }

  // ask the lumen about every node that is (partly) inside the body: one call for all
  const int kq = std::max(0, k - 1);
  m.spec.lumen->query_batch(std::span<const Vec3>(s.x.data() + kq, n - kq),
                            std::span<LumenSample>(w.samples.data() + kq, n - kq),
                            std::span<std::int32_t>(s.hints.data() + kq, n - kq));

  // explicit forces at the start of the step: applied, gravity, contact springs, blood flow
  const Vec3 g(0.0, 0.0, -m.spec.gravity * m.node_mass);
  for (int i = 0; i < n; ++i) {
    w.f[i] = s.f_applied[i] + g;
    w.contact_k[i] = 0.0;
    w.contact_d[i] = 0.0;
    w.contact_f0[i] = 0.0;
    w.friction_c[i] = 0.0;
    w.viscous_c[i] = 0.0;
    w.blood_v[i].setZero();
    w.blood_f[i] = 0.0;
  }
  for (int i = k; i < n; ++i) {
    // collision, paper eq. (1)-(2): K = E S / X up to max_deformation, stiff beyond
    const LumenSample& ls = w.samples[i];
    const double dX = r_inst - ls.clearance;
    if (!(dX > 0.0)) continue;
    // one paper element covers the rod length 2r whose footprint is S = pi r^2: a node of
    // length l_c carries K l_c / (2r), so the wall's stiffness per length does not depend on
    // the discretization (docs/physics.md §3)
    const double l_c = (i == n - 1) ? 0.5 * h : h;
    const double k_wall = calc_node_wall_stiffness(m, ls.wall_thickness, l_c);
    double f_spring = 0.0;
    double kc = 0.0;
    if (dX <= fp.collision.max_deformation) {
      f_spring = k_wall * dX;
      kc = k_wall;
    } else {
      const double k_stiff = fp.collision.stiff_wall_stiffness * l_c;
      f_spring =
          k_wall * fp.collision.max_deformation + k_stiff * (dX - fp.collision.max_deformation);
      kc = k_stiff;
      rep.events |= kEventExcessiveDeformation;
    }
    w.contact_n[i] = ls.n_wall;
    w.contact_k[i] = kc;
    w.contact_d[i] = fp.collision.damping_ratio * 2.0 * std::sqrt(kc * m.node_mass);
    w.contact_f0[i] = f_spring;
    w.f[i] += f_spring * ls.n_wall;

    // friction, paper eq. (3): mu F_c against the sliding of the rod surface (axial, lateral
    // and rotational), regularized to a viscous law below stick_velocity
    const Vec3 v_t = s.v[i] - s.v[i].dot(ls.n_wall) * ls.n_wall;
    const double omega =
        0.5 * (s.twist_rate[std::max(0, i - 1)] + s.twist_rate[std::min(n - 2, i)]);
    const double speed2 = v_t.squaredNorm() + (r_inst * omega) * (r_inst * omega);
    const double v0 = fp.friction.stick_velocity;
    w.friction_c[i] = fp.friction.mu * f_spring / std::sqrt(speed2 + v0 * v0);
  }
  for (int i = kq; i < n; ++i) {
    // blood flow (paper eq. 5-9) and viscous drag (eq. 10-11) on the immersed cell
    const double l = w.immersed[i];
    if (l <= 0.0) continue;
    const LumenSample& ls = w.samples[i];
    const double qf = std::abs(ls.flow_along_tangent);
    const Vec3 dir = ls.flow_along_tangent >= 0.0 ? ls.tangent : Vec3(-ls.tangent);
    const double fb = calc_blood_force(fp.blood.viscosity, l, ls.radius, qf, m.contact_area);
    w.blood_f[i] = fb;
    w.blood_dir[i] = dir;
    w.blood_v[i] = calc_mean_blood_velocity(qf, ls.radius, r_inst) * dir;
    w.viscous_c[i] = fp.viscous.stokes_k * fp.blood.viscosity * l;
    if (m.spec.apply_flow_forces && i >= k) w.f[i] += fb * dir;
  }

  // elastic forces: stretching springs EA/h and quadratic bending EI/(2h^3)|x_{i-1}-2x_i+x_{i+1}|^2
  const double ks = m.stretch_stiffness;
  const double kb = m.bend_stiffness / (h * h * h);
  // only elements that touch a free node matter: edges from node k-2, stencils centred from k-1
  const int n0 = std::max(0, k - 2);
  for (int e = n0; e + 1 < n; ++e) {
    const Vec3 dv = s.x[e + 1] - s.x[e];
    const double l = dv.norm();
    const Vec3 t = dv / l;
    const Vec3 fs = ks * (l - h) * t;
    w.f[e] += fs;
    w.f[e + 1] -= fs;
  }
  for (int i = n0 + 1; i + 1 < n; ++i) {
    const Vec3 b = s.x[i - 1] - 2.0 * s.x[i] + s.x[i + 1];
    w.f[i - 1] -= kb * b;
    w.f[i] += 2.0 * kb * b;
    w.f[i + 1] -= kb * b;
  }

  // assemble (M/dt^2 + C/dt + K) dx = M v/dt + f for the rows from node n0 on
  const int ndof = 3 * n;
  std::fill(w.band.begin() + static_cast<std::ptrdiff_t>(3 * n0) * (kBand + 1), w.band.end(), 0.0);
  const detail::BandView a{w.band.data(), ndof, kBand};
  const double m_dt2 = m.node_mass / (dt * dt);
  const double c_mass = m.spec.mass_damping * m.node_mass;
  for (int i = n0; i < n; ++i) {
    detail::add_diag_scalar(a, i, m_dt2);
    if (i < k) continue;
    detail::add_diag_scalar(a, i, (c_mass + w.viscous_c[i]) / dt);
    if (w.contact_k[i] > 0.0) {
      const Vec3& nn = w.contact_n[i];
      const Mat3 nnt = nn * nn.transpose();
      const Mat3 blk = (w.contact_k[i] + w.contact_d[i] / dt) * nnt +
                       (w.friction_c[i] / dt) * (Mat3::Identity() - nnt);
      detail::add_diag_block(a, i, blk);
    }
  }
  for (int e = n0; e + 1 < n; ++e) {
    const Vec3 dv = s.x[e + 1] - s.x[e];
    const double l = dv.norm();
    const Vec3 t = dv / l;
    const Mat3 tt = t * t.transpose();
    // geometric stiffness only when stretched, so the matrix stays positive definite
    const Mat3 hs = ks * (tt + std::max(0.0, 1.0 - h / l) * (Mat3::Identity() - tt));
    detail::add_diag_block(a, e, hs);
    detail::add_diag_block(a, e + 1, hs);
    detail::add_offdiag_block(a, e + 1, e, -hs);
  }
  const double kbd = kb * (1.0 + m.spec.stiffness_damping / dt);
  static constexpr double kStencil[3] = {1.0, -2.0, 1.0};
  for (int i = n0 + 1; i + 1 < n; ++i) {
    for (int p = 0; p < 3; ++p) {
      for (int c = 0; c <= p; ++c) {
        const double v = kbd * kStencil[p] * kStencil[c];
        for (int r = 0; r < 3; ++r) a.at(3 * (i - 1 + p) + r, 3 * (i - 1 + c) + r) += v;
      }
    }
  }
  for (int i = k; i < n; ++i) {
    const Vec3 b = m.node_mass * s.v[i] / dt + w.f[i] + w.viscous_c[i] * w.blood_v[i];
    w.rhs[3 * i] = b.x();
    w.rhs[3 * i + 1] = b.y();
    w.rhs[3 * i + 2] = b.z();
  }

  const int kdof = 3 * k;
  // move the known sheath increments to the free rows' right-hand side
  for (int r = kdof; r < std::min(ndof, kdof + kBand); ++r) {
    for (int c = std::max(0, r - kBand); c < kdof; ++c) w.rhs[r] -= a.at(r, c) * w.dx[c];
  }

  // solve the free block
  bool ok = true;
  if (kdof < ndof) {
    const detail::BandView af{w.band.data() + static_cast<std::size_t>(kdof) * (kBand + 1),
                              ndof - kdof, kBand};
    ok = detail::band_cholesky(af);
    if (ok) {
      detail::band_solve(af, w.rhs.data() + kdof);
      for (int r = kdof; r < ndof; ++r) w.dx[r] = w.rhs[r];
    }
  }
  // update positions and velocities. The constraint force on the sheath nodes follows from the
  // momentum balance of the whole rod, since internal forces cancel:
  // reaction = sum_i m (v_i^{n+1} - v_i^n)/dt - sum_i f_ext,i (as applied by the implicit step)
  Vec3 reaction = Vec3::Zero();
  for (int i = 0; i < n; ++i) {
    const Vec3 dxi(w.dx[3 * i], w.dx[3 * i + 1], w.dx[3 * i + 2]);
    const Vec3 v_new = dxi / dt;
    Vec3 f_ext = s.f_applied[i] + g;
    if (i >= k) {
      f_ext += w.contact_f0[i] * w.contact_n[i] - (c_mass + w.viscous_c[i]) * v_new +
               w.viscous_c[i] * w.blood_v[i];
      if (m.spec.apply_flow_forces) f_ext += w.blood_f[i] * w.blood_dir[i];
      if (w.contact_k[i] > 0.0) {
        const Vec3& nn = w.contact_n[i];
        const double vn = nn.dot(v_new);
        f_ext -=
            (w.contact_k[i] * dt + w.contact_d[i]) * vn * nn + w.friction_c[i] * (v_new - vn * nn);
      }
    }
    reaction += m.node_mass * (v_new - s.v[i]) / dt - f_ext;
    s.x[i] += dxi;
    s.v[i] = v_new;
  }

  // torsion: edges e in [0, n-1) with angle phi_e; edges [0, k-1) lie in the sheath
  const int ne = n - 1;
  const int ke = k - 1;
  const double kt = m.twist_stiffness / h;
  const double ktd = kt * (1.0 + m.spec.stiffness_damping / dt);
  const double jm = m.node_inertia;
  for (int e = 0; e < ne; ++e) w.dphi[e] = (e < ke) ? in.rotation - s.twist[e] : 0.0;
  {
    const int nf = ne - ke;
    for (int f = 0; f < nf; ++f) {
      const int e = ke + f;
      // rotational friction torque coefficient r^2 c_f of the contact nodes at each end
      const double cf = 0.5 * r_inst * r_inst * (w.friction_c[e] + w.friction_c[e + 1]);
      double diag = jm / (dt * dt) + (m.spec.mass_damping * jm + cf) / dt;
      double tau = jm * s.twist_rate[e] / dt;
      if (e > 0) {
        diag += ktd;
        tau -= kt * (s.twist[e] - s.twist[e - 1]);
      }
      if (e + 1 < ne) {
        diag += ktd;
        tau -= kt * (s.twist[e] - s.twist[e + 1]);
      }
      if (e - 1 >= 0 && e - 1 < ke) tau += ktd * w.dphi[e - 1];
      w.tdiag[f] = diag;
      w.tsub[f] = -ktd;
      w.trhs[f] = tau;
    }
    ok = ok && detail::tridiag_solve(std::span<double>(w.tdiag.data(), nf),
                                     std::span<double>(w.tsub.data(), nf),
                                     std::span<double>(w.trhs.data(), nf));
    for (int f = 0; f < nf; ++f) w.dphi[ke + f] = w.trhs[f];
  }
  for (int e = 0; e < ne; ++e) {
    s.twist[e] += w.dphi[e];
    s.twist_rate[e] = w.dphi[e] / dt;
  }
  if (ke >= 1 && ke < ne) {
    rep.torque_proximal = kt * (s.twist[ke - 1] - s.twist[ke]) +
                          kt * m.spec.stiffness_damping * (s.twist_rate[ke - 1] - s.twist_rate[ke]);
  }

  // report the forces the implicit step applied (end-of-step values of eq. 1, 3, 10)
  for (int i = 0; i < n; ++i) {
    NodeContact& nc = s.contact[i];
    nc = NodeContact{};
    s.deformation[i] = 0.0;
    if (i < k || w.contact_k[i] <= 0.0) continue;
    const Vec3& nn = w.contact_n[i];
    const Vec3 dxi = s.v[i] * dt;
    const double into_wall = -nn.dot(dxi);
    const double fc = std::max(
        0.0, w.contact_f0[i] + w.contact_k[i] * into_wall + w.contact_d[i] * into_wall / dt);
    const Vec3 v_t = s.v[i] - s.v[i].dot(nn) * nn;
    const double omega =
        0.5 * (s.twist_rate[std::max(0, i - 1)] + s.twist_rate[std::min(ne - 1, i)]);
    const double speed = std::sqrt(v_t.squaredNorm() + (r_inst * omega) * (r_inst * omega));
    const double ff = w.friction_c[i] * speed;
    nc.deformation = r_inst - w.samples[i].clearance + into_wall;
    nc.normal_force = fc;
    nc.friction_force = ff;
    nc.n_wall = nn;
    s.deformation[i] = nc.deformation;
    rep.f_collision += fc;
    rep.f_friction += ff;
    rep.max_deformation = std::max(rep.max_deformation, nc.deformation);
    ++rep.contacts;
  }
  for (int i = kq; i < n; ++i) {
    rep.f_blood += w.blood_f[i];
    if (w.viscous_c[i] > 0.0) {
      const Vec3 vrel = s.v[i] - w.blood_v[i];
      rep.f_viscous += w.viscous_c[i] * vrel.norm();
    }
  }
  rep.f_proximal = reaction.dot(d_access);
  detail::calc_proximal_parts(m, s, w, k, rep);  // what f_proximal is made of (proximal_parts.cpp)
  rep.f_sum = rep.f_collision + rep.f_friction + rep.f_blood + rep.f_viscous;
  rep.f_fused = calc_fused_force(m.spec.fusion, rep.components());
  s.t += dt;
  rep.t = s.t;
  rep.insertion = q;
  rep.rotation = in.rotation;
  rep.p_tip = s.x[n - 1];
  s.input = in;
  ++s.n_steps;

  // never let a non-finite state out: zero the forces, flag it, restart straight in the sheath
  const double check = rep.f_sum + rep.f_proximal + rep.torque_proximal + rep.p_tip.sum() +
                       s.x[n / 2].sum() + s.twist[ne - 1];
  if (!ok || !std::isfinite(check)) {
    const double t = s.t;
    detail::place_in_sheath(m, s, q, in.rotation);
    s.t = t;
    StepReport z;
    z.t = t;
    z.insertion = q;
    z.rotation = in.rotation;
    z.p_tip = s.x[n - 1];
    z.events = rep.events | kEventNonFinite;
    rep = z;
    ++s.n_faults;
  }
  s.report = rep;
}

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
