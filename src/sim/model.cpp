#include "angioforce/sim/model.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "band_solver.hpp"
#include "sim_internal.hpp"

namespace af {
namespace {

void require(bool ok, const char* field, double value, const char* rule) {
  if (ok) return;
  std::ostringstream msg;
  msg.precision(6);
  msg << field << " = " << value << " " << rule;
  throw std::invalid_argument(msg.str());
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }
bool finite_nonneg(double v) { return std::isfinite(v) && v >= 0.0; }

// "must be in [lo, hi]" (or "> lo", "<= hi"), the wording of the scenario reader
std::string describe(const FieldRange& r) {
  std::ostringstream t;
  t.precision(6);
  const bool has_lo = std::isfinite(r.lo), has_hi = std::isfinite(r.hi);
  if (has_lo && !has_hi) {
    t << (r.lo_open ? "must be > " : "must be >= ") << r.lo;
  } else if (!has_lo && has_hi) {
    t << (r.hi_open ? "must be < " : "must be <= ") << r.hi;
  } else {
    t << "must be in " << (r.lo_open ? "(" : "[") << r.lo << ", " << r.hi
      << (r.hi_open ? ")" : "]");
  }
  return t.str();
}

void require_in(const FieldRange& r, const char* field, double value) {
  if (!r.holds(value)) require(false, field, value, describe(r).c_str());
}

}  // namespace

void validate(const ModelSpec& spec) {
  // what the rest of the engine relies on
  if (!spec.lumen) throw std::invalid_argument("model: no vessel lumen given");
  validate(spec.instrument);
  (void)spec.instrument.node_arc_lengths();  // throws when too few nodes for the grading
  require_in(kDtRange, "sim.dt_s", spec.dt);
  require(std::isfinite(spec.gravity), "sim.gravity_m_s2", spec.gravity, "must be finite");
  require(finite_nonneg(spec.mass_damping), "sim.mass_damping_per_s", spec.mass_damping,
          "must be >= 0");
  require(finite_nonneg(spec.stiffness_damping), "sim.stiffness_damping_s", spec.stiffness_damping,
          "must be >= 0");
  require(all_finite(spec.access.point), "vessel.access.point_m", spec.access.point.norm(),
          "must be finite");
  const double dn = spec.access.direction.norm();
  require(std::isfinite(dn) && dn > 1e-12, "vessel.access.direction |d|", dn,
          "must be a finite non-zero vector");
  const CollisionParams& c = spec.forces.collision;
  require(finite_positive(c.wall_modulus), "forces.collision.wall_modulus_pa", c.wall_modulus,
          "must be > 0");
  require(finite_positive(c.max_deformation), "forces.collision.max_deformation_m",
          c.max_deformation, "must be > 0");
  require(finite_nonneg(c.damping_ratio), "forces.collision.damping_ratio", c.damping_ratio,
          "must be >= 0");
  require(finite_positive(c.stiff_wall_stiffness), "forces.collision.stiff_wall_stiffness_n_per_m2",
          c.stiff_wall_stiffness, "must be > 0");
  require(finite_nonneg(spec.forces.friction.mu), "forces.friction.mu", spec.forces.friction.mu,
          "must be >= 0");
  require_in(kStickVelocityRange, "forces.friction.stick_velocity_m_s",
             spec.forces.friction.stick_velocity);
  require(finite_nonneg(spec.forces.blood.viscosity), "forces.blood.viscosity_pa_s",
          spec.forces.blood.viscosity, "must be >= 0");
  require(finite_nonneg(spec.forces.viscous.stokes_k), "forces.viscous.stokes_k",
          spec.forces.viscous.stokes_k, "must be >= 0");
  double wsum = 0.0;
  for (int i = 0; i < kNumComponents; ++i) {
    const double wi = spec.fusion.w[static_cast<std::size_t>(i)];
    require(std::isfinite(wi), "fusion.weights", wi, "must be finite");
    if (spec.fusion.used[static_cast<std::size_t>(i)]) wsum += wi;
  }
  require(std::abs(wsum - 1.0) < 1e-6, "fusion weights sum", wsum, "must be 1");
}

Model build_model(ModelSpec spec) {
  validate(spec);
  spec.access.direction /= spec.access.direction.norm();  // (validated: finite, non-zero)

  // derive the discretization: node places, then per-node and per-edge properties
  Model m;
  const InstrumentParams& ip = spec.instrument;
  const int n = ip.n_nodes;
  m.n_nodes = n;
  m.u = ip.node_arc_lengths();  // throws when too few nodes for the grading
  const auto nn = static_cast<std::size_t>(n);
  m.edge_len.resize(nn - 1);
  for (int e = 0; e + 1 < n; ++e) m.edge_len[e] = m.u[e] - m.u[e + 1];
  m.h = *std::min_element(m.edge_len.begin(), m.edge_len.end());
  m.mass.resize(nn);
  m.radius.resize(nn);
  m.area.resize(nn);
  m.ei.resize(nn);
  m.rest_turn.assign(nn, 0.0);
  m.node_gj.assign(nn, 0.0);
  m.edge_ea.resize(nn - 1);
  m.inv_edge_len.resize(nn - 1);
  m.joint_weight.assign(nn, 0.0);
  m.edge_inertia.resize(nn - 1);
  for (int i = 0; i < n; ++i) {
    const RodPoint q = ip.at(m.u[i]);
    // a node carries half of each adjacent edge; an end node a whole edge (as the uniform rod
    // always did: every node the same mass)
    const double lo = i + 1 < n ? m.edge_len[i] : m.edge_len[i - 1];
    const double hi = i > 0 ? m.edge_len[i - 1] : m.edge_len[i];
    const double cell = 0.5 * (lo + hi);
    m.mass[i] = q.rho_a * cell;
    m.radius[i] = q.radius;
    m.area[i] = kPi * q.radius * q.radius;
    m.ei[i] = q.ei;
    m.node_gj[i] = q.gj / cell;
    if (i > 0 && i + 1 < n) m.joint_weight[i] = q.ei / (0.5 * (m.edge_len[i - 1] + m.edge_len[i]));
    if (i > 0 && i + 1 < n) {
      // rest turning angle: the rest curvature integrated over the node's cell
      m.rest_turn[i] =
          ip.rest_turn(m.u[i] - 0.5 * m.edge_len[i], m.u[i] + 0.5 * m.edge_len[i - 1], 64);
      if (m.rest_turn[i] != 0.0) m.shaped = true;
    }
  }
  for (int e = 0; e + 1 < n; ++e) {
    const RodPoint q = ip.at(0.5 * (m.u[e] + m.u[e + 1]));
    m.edge_ea[e] = q.ea / m.edge_len[e];
    m.inv_edge_len[e] = 1.0 / m.edge_len[e];
    m.edge_inertia[e] = q.rho_j * m.edge_len[e];
  }
  const RodPoint tip = ip.at(0.0);
  m.node_mass = m.mass[nn - 1];
  m.node_inertia = m.edge_inertia[nn - 2];
  m.stretch_stiffness = m.edge_ea[nn - 2];
  m.bend_stiffness = tip.ei;
  m.twist_stiffness = tip.gj;
  m.contact_area = kPi * tip.radius * tip.radius;
  m.spec = std::move(spec);
  return m;
}

State make_state(const Model& m) {
  const auto n = static_cast<std::size_t>(m.n_nodes);
  State s;
  s.x.resize(n);
  s.v.assign(n, Vec3::Zero());
  s.twist.assign(n - 1, 0.0);
  s.twist_rate.assign(n - 1, 0.0);
  s.ref_dir.assign(n - 1, any_orthogonal(m.spec.access.direction));
  s.hints.assign(n, -1);
  s.hints_mid.assign(n - 1, -1);
  s.contact.assign(n, NodeContact{});
  s.f_applied.assign(n, Vec3::Zero());
  detail::place_in_sheath(m, s, 0.0, 0.0);
  s.report.p_tip = s.x.back();
  return s;
}

Workspace make_workspace(const Model& m) {
  const auto n = static_cast<std::size_t>(m.n_nodes);
  const std::size_t ndof = 3 * n;
  Workspace w;
  w.samples.resize(n);
  w.band.assign(n * detail::kBlockStride, 0.0);
  w.rhs.assign(ndof, 0.0);
  w.dx.assign(ndof, 0.0);
  w.f.assign(n, Vec3::Zero());
  w.tdiag.assign(n, 0.0);
  w.tsub.assign(n, 0.0);
  w.trhs.assign(n, 0.0);
  w.dphi.assign(n, 0.0);
  w.immersed.assign(n, 0.0);
  w.contact_n.assign(n, Vec3::UnitX());
  w.contact_k.assign(n, 0.0);
  w.contact_d.assign(n, 0.0);
  w.contact_f0.assign(n, 0.0);
  w.friction_c.assign(n, 0.0);
  w.viscous_c.assign(n, 0.0);
  w.blood_v.assign(n, Vec3::Zero());
  w.blood_f.assign(n, 0.0);
  w.blood_dir.assign(n, Vec3::UnitX());
  w.tangent.assign(n, Vec3::UnitX());
  w.edge_l.assign(n, 0.0);
  w.ref_twist.assign(n, 0.0);
  w.rest_c.assign(n + 1, Vec3::Zero());
  w.bend_w.assign(n + 1, 0.0);
  w.samples_mid.resize(n - 1);
  w.mid_n.assign(n - 1, Vec3::UnitX());
  w.mid_k.assign(n - 1, 0.0);
  w.mid_d.assign(n - 1, 0.0);
  w.mid_f0.assign(n - 1, 0.0);
  w.mid_cf.assign(n - 1, 0.0);
  w.mid_list.assign(n - 1, 0);
  w.mid_q.assign(n - 1, Vec3::Zero());
  w.mid_s.resize(n - 1);
  w.mid_h.assign(n - 1, -1);
  return w;
}

}  // namespace af
