// Coaxial instrument sets (docs/physics.md §8): each instrument stepped by the single-rod step,
// outer first (block Gauss-Seidel); an inner rod's lumen is composite (the outer rods' moving
// centerlines over their covered length, the vessel beyond), and the inner contact's reaction is
// applied to the outer rod, under-relaxed by the local stiffness ratio.
#include "angioforce/sim/coaxial.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <stdexcept>

#include "sim_internal.hpp"

namespace af {

namespace {

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument(msg); }

// safety factors on the stiffness ratio of the relaxation (docs/physics.md §8): measured, not
// derived. The ratio alone (factor 1) let a stiff wire in a shaped catheter diverge; 30 on both
// parts is the setting under which the capstan test holds (10 / 100 did not)
constexpr double kNormalSafety = 30.0;
constexpr double kFrictionSafety = 30.0;

// accepted insertion of a step's input, as accept_input in step.cpp decides it
double accepted_insertion(const Model& m, const State& s, const DeviceInput& in) noexcept {
  const bool ok = std::isfinite(in.insertion) && std::isfinite(in.rotation) &&
                  in.insertion >= 0.0 && in.insertion <= m.u[2];
  return ok ? in.insertion : s.input.insertion;
}

// squared distance of p to segment (a, b) and the parameter of the nearest point
inline double seg_dist2(const Vec3& p, const Vec3& a, const Vec3& b, double& t) noexcept {
  const Vec3 ab = b - a;
  const double l2 = ab.squaredNorm();
  t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).squaredNorm();
}

// node j of instrument m whose rest arc from the tip brackets u: u[j] >= u > u[j+1]
int segment_at(const Model& m, double u) noexcept {
  const auto it = std::upper_bound(m.u.begin(), m.u.end(), u, std::greater<double>());
  const int j = static_cast<int>(it - m.u.begin()) - 1;
  return std::clamp(j, 0, m.n_nodes - 2);
}

}  // namespace

CoaxialSpec make_coaxial_spec(const ModelSpec& base, const std::vector<InstrumentParams>& set,
                              const CoaxialParams& device) {
  CoaxialSpec cs;
  cs.device = device;
  for (const InstrumentParams& ip : set) {
    ModelSpec s = base;
    s.instrument = ip;
    s.name = base.name + "/" + ip.name;
    cs.instruments.push_back(std::move(s));
  }
  return cs;
}

void validate(const CoaxialSpec& spec) {
  const std::size_t n = spec.instruments.size();
  if (n < 2 || n > 3) {
    fail("instruments: a coaxial set has 2 or 3 instruments, got " + std::to_string(n));
  }
  const CoaxialParams& d = spec.device;
  if (!std::isfinite(d.mu) || d.mu < 0.0)
    fail("coaxial.mu = " + std::to_string(d.mu) + " must be >= 0");
  if (!std::isfinite(d.contact_stiffness) || !(d.contact_stiffness > 0.0))
    fail("coaxial.contact_stiffness_n_per_m2 must be > 0");
  if (!std::isfinite(d.exit_fade) || !(d.exit_fade > 0.0)) fail("coaxial.exit_fade_m must be > 0");
  const ModelSpec& first = spec.instruments.front();
  for (std::size_t k = 0; k < n; ++k) {
    const ModelSpec& s = spec.instruments[k];
    const std::string at = "instruments[" + std::to_string(k) + "]";
    try {
      validate(s);
    } catch (const std::invalid_argument& e) {
      fail(at + ": " + e.what());
    }
    if (s.lumen != first.lumen || s.dt != first.dt || !(s.access.point == first.access.point) ||
        !((s.access.direction.normalized() - first.access.direction.normalized()).norm() < 1e-12)) {
      fail(at + ": every instrument of a set shares the vessel, the access and sim.dt_s");
    }
    if (k == 0) continue;
    // it must fit in the lumen of the one around it, over the whole length they share
    const InstrumentParams& outer = spec.instruments[k - 1].instrument;
    const InstrumentParams& inner = s.instrument;
    const double len = std::min(outer.length, inner.length);
    for (int j = 0; j <= 400; ++j) {
      const double u = len * j / 400.0;
      const RodPoint po = outer.at(u);
      const double ri = std::sqrt(std::max(0.0, po.radius * po.radius - po.area / kPi));
      // the inner's widest point anywhere along it against the outer's narrowest lumen
      const double r_in = inner.at(std::min(u, inner.length)).radius;
      if (!(r_in < ri)) {
        std::ostringstream os;
        os.precision(6);
        os << at << " (" << inner.name << ", outer radius " << r_in
           << " m) does not fit in the lumen of "
           << "instruments[" << k - 1 << "] (" << outer.name << ", inner radius " << ri << " m at "
           << u << " m from its tip)";
        fail(os.str());
      }
    }
  }
}

CoaxialModel build_coaxial_model(CoaxialSpec spec) {
  validate(spec);
  CoaxialModel cm;
  const int n = static_cast<int>(spec.instruments.size());
  cm.lumens.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    ModelSpec s = spec.instruments[static_cast<std::size_t>(k)];
    if (k > 0) {
      cm.lumens[k] = std::make_shared<CoaxialLumen>(s.lumen, k);
      s.lumen = cm.lumens[k];
    }
    cm.models.push_back(build_model(std::move(s)));
    const Model& m = cm.models.back();
    std::vector<double> ri(static_cast<std::size_t>(m.n_nodes)), mpl(ri.size()), ea(ri.size());
    for (int i = 0; i < m.n_nodes; ++i) {
      const RodPoint q = m.spec.instrument.at(m.u[i]);
      ri[i] = std::sqrt(std::max(0.0, q.radius * q.radius - q.area / kPi));
      mpl[i] = q.rho_a;
      ea[i] = q.ea;
    }
    cm.inner_radius.push_back(std::move(ri));
    cm.mass_per_length.push_back(std::move(mpl));
    cm.axial_stiffness.push_back(std::move(ea));
  }
  cm.spec = std::move(spec);
  return cm;
}

CoaxialState make_coaxial_state(const CoaxialModel& m) {
  CoaxialState cs;
  for (const Model& mk : m.models) {
    const auto nn = static_cast<std::size_t>(mk.n_nodes);
    cs.s.push_back(make_state(mk));
    cs.f_user.emplace_back(nn, Vec3::Zero());
    cs.reaction.emplace_back(nn, Vec3::Zero());
    cs.reaction_friction.emplace_back(nn, Vec3::Zero());
    cs.omega.emplace_back(nn, 1.0);
    cs.omega_friction.emplace_back(nn, 1.0);
    cs.records.emplace_back(2 * nn - 1);
    cs.vessel_hints.emplace_back(2 * nn - 1, -1);
  }
  cs.device.resize(m.models.size());
  return cs;
}

CoaxialWorkspace make_coaxial_workspace(const CoaxialModel& m) {
  CoaxialWorkspace cw;
  std::size_t most = 0;
  for (const Model& mk : m.models) {
    const auto nn = static_cast<std::size_t>(mk.n_nodes);
    cw.w.push_back(make_workspace(mk));
    cw.raw.emplace_back(nn, Vec3::Zero());
    cw.raw_friction.emplace_back(nn, Vec3::Zero());
    cw.ratio.emplace_back(nn, 0.0);
    cw.ratio_friction.emplace_back(nn, 0.0);
    most = std::max(most, 2 * nn - 1);
  }
  cw.q_pts.assign(most, Vec3::Zero());
  cw.q_out.resize(most);
  cw.q_hint.assign(most, -1);
  cw.q_index.assign(most, 0);
  return cw;
}

// ---------------------------------------------------------------------------------------------
// the composite lumen

void CoaxialLumen::query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                               std::span<std::int32_t> hints) const noexcept {
  if (!m_ || !s_ || !w_) {
    vessel_->query_batch(points, out, hints);
    return;
  }
  const CoaxialModel& cm = *m_;
  const Model& me = cm.models[self_];
  const int n = me.n_nodes;
  const int n_el = 2 * n - 1;
  std::vector<CoaxialContactRecord>& rec = s_->records[self_];
  std::vector<std::int32_t>& vh = s_->vessel_hints[self_];
  const CoaxialParams& dp = cm.spec.device;
  int n_out = 0;
  for (std::size_t pi = 0; pi < points.size(); ++pi) {
    const Vec3& p = points[pi];
    // the hint carries the element id: node i, or n + e for the midpoint of edge e
    const int id = hints[pi];
    bool inside = false;
    if (id >= 0 && id < n_el) {
      const double u_self = id < n ? me.u[id] : 0.5 * (me.u[id - n] + me.u[id - n + 1]);
      const double a = q_self_ - u_self;  // [m] path length from the access point
      for (int o = self_ - 1; o >= 0 && !inside; --o) {
        const Model& mo = cm.models[o];
        const State& so = s_->s[o];
        const double qo = so.input.insertion;
        if (a > qo + 0.02) continue;  // far beyond its tip along the path
        // start from the segment at the same path length, walk to the nearest one
        const int jlo = std::max(0, detail::first_free_node(mo, qo) - 2);
        int j = std::max(jlo, segment_at(mo, qo - a));
        double t = 0.0;
        double d2 = seg_dist2(p, so.x[j], so.x[j + 1], t);
        for (int it = 0; it < 64; ++it) {
          double tt = 0.0;
          if (j > jlo) {
            const double dm = seg_dist2(p, so.x[j - 1], so.x[j], tt);
            if (dm < d2) {
              d2 = dm;
              t = tt;
              --j;
              continue;
            }
          }
          if (j + 2 < mo.n_nodes) {
            const double dp2 = seg_dist2(p, so.x[j + 1], so.x[j + 2], tt);
            if (dp2 < d2) {
              d2 = dp2;
              t = tt;
              ++j;
              continue;
            }
          }
          break;
        }
        const double u_near = mo.u[j] - t * (mo.u[j] - mo.u[j + 1]);
        const double fade = std::clamp(u_near / dp.exit_fade, 0.0, 1.0);  // u = 0 at its tip
        if (!(fade > 0.0)) continue;
        inside = true;
        const Vec3 c = so.x[j] + t * (so.x[j + 1] - so.x[j]);
        // next to the access point both rods are clamped on the sheath's axis, and the clamp
        // joints' stiffness (EI / l0^3 with l0 down to 0.1 h) is no ratio of the two rods':
        // the sheath holds them coaxial there, so the first free edge of each feels no contact
        const int kf_self = detail::first_free_node(me, q_self_);
        const int kf_o = jlo + 2;
        const int node_self = id < n ? id : id - n;
        if (node_self <= kf_self || j <= kf_o) {
          LumenSample ls = w_->w[o].samples[std::min(j + 1, mo.n_nodes - 1)];
          ls.clearance = 1.0;  // [m] clear: no contact
          ls.flow_along_tangent = 0.0;
          out[pi] = ls;
          rec[id].outer = -1;
          break;
        }
        const Vec3 to_axis = c - p;
        const double dist = std::sqrt(d2);
        const double r_lumen = (1.0 - t) * cm.inner_radius[o][j] + t * cm.inner_radius[o][j + 1];
        // the outer's vessel sample at its nearer node: branch, centerline place, flow
        const int jn = t < 0.5 ? j : j + 1;
        LumenSample ls = w_->w[o].samples[jn];
        ls.clearance = r_lumen - dist;
        if (dist > 1e-12) {
          ls.n_wall = to_axis / dist;
        } else {
          ls.n_wall = any_orthogonal((so.x[j + 1] - so.x[j]).normalized());
        }
        ls.radius = r_lumen;
        ls.flow_along_tangent = 0.0;  // no blood flows inside the catheter
        ls.contact_stiffness = dp.contact_stiffness * fade;
        ls.contact_mu = dp.mu;
        ls.wall_velocity = (1.0 - t) * so.v[j] + t * so.v[j + 1];
        out[pi] = ls;
        rec[id] = CoaxialContactRecord{o, j, t, fade, ls.wall_velocity};
      }
    }
    if (inside) continue;
    if (id >= 0 && id < n_el) rec[id].outer = -1;
    w_->q_pts[n_out] = p;
    w_->q_hint[n_out] = (id >= 0 && id < n_el) ? vh[id] : -1;
    w_->q_index[n_out] = static_cast<std::int32_t>(pi);
    ++n_out;
  }
  if (n_out == 0) return;
  vessel_->query_batch(std::span<const Vec3>(w_->q_pts.data(), n_out),
                       std::span<LumenSample>(w_->q_out.data(), n_out),
                       std::span<std::int32_t>(w_->q_hint.data(), n_out));
  for (int j = 0; j < n_out; ++j) {
    const int pi = w_->q_index[j];
    out[pi] = w_->q_out[j];
    const int id = hints[pi];
    if (id >= 0 && id < n_el) vh[id] = w_->q_hint[j];
  }
}

// ---------------------------------------------------------------------------------------------
// the step of a set

namespace {

// the force the implicit step applied to one contact element against a device's wall, and its
// reaction onto the outer rod
void react(const CoaxialModel& cm, CoaxialState& cs, CoaxialWorkspace& cw, int k,
           const CoaxialContactRecord& r, const Vec3& nn, const Vec3& v, double f0, double k_dt,
           double damping, double cf, double ei_in, double mpl_in, double ea_in) noexcept {
  const Vec3 vr = v - r.wall_velocity;
  const double vrn = nn.dot(vr);
  const double fn = std::max(0.0, f0 - k_dt * nn.dot(v) - damping * vrn);
  const Vec3 ff = -cf * (vr - vrn * nn);
  DeviceContactReport& dr = cs.device[k];
  dr.f_normal += fn;
  dr.f_friction += ff.norm();
  ++dr.contacts;
  const int o = r.outer;
  const int j = r.seg;
  cw.raw[o][j] -= (1.0 - r.t) * fn * nn;
  cw.raw[o][j + 1] -= r.t * fn * nn;
  cw.raw_friction[o][j] -= (1.0 - r.t) * ff;
  cw.raw_friction[o][j + 1] -= r.t * ff;
  // the relaxation of the outer's nodes: the ratio of the inner's stiffness to the outer's at
  // the contact: bending and mass per length for the normal part, axial stiffness and mass for
  // friction, which acts mostly along the rods (docs/physics.md §8)
  const Model& mo = cm.models[o];
  for (const int jj : {j, j + 1}) {
    const double gm = mpl_in / cm.mass_per_length[o][jj];
    cw.ratio[o][jj] = std::max(cw.ratio[o][jj], std::max(ei_in / mo.ei[jj], gm));
    cw.ratio_friction[o][jj] =
        std::max(cw.ratio_friction[o][jj], std::max(ea_in / cm.axial_stiffness[o][jj], gm));
  }
}

void collect_reaction(const CoaxialModel& cm, CoaxialState& cs, CoaxialWorkspace& cw,
                      int k) noexcept {
  const Model& m = cm.models[k];
  const State& s = cs.s[k];
  const Workspace& w = cw.w[k];
  const int n = m.n_nodes;
  const double dt = m.spec.dt;
  const int kf = detail::first_free_node(m, s.input.insertion);
  const std::vector<CoaxialContactRecord>& rec = cs.records[k];
  const std::vector<double>& mpl = cm.mass_per_length[k];
  const std::vector<double>& ea = cm.axial_stiffness[k];
  for (int i = kf; i < n; ++i) {
    if (!(w.contact_k[i] > 0.0) || rec[i].outer < 0 || !(w.samples[i].contact_stiffness > 0.0))
      continue;
    react(cm, cs, cw, k, rec[i], w.contact_n[i], s.v[i], w.contact_f0[i], w.contact_k[i] * dt,
          w.contact_d[i], w.friction_c[i], m.ei[i], mpl[i], ea[i]);
  }
  for (int e = kf; e + 1 < n; ++e) {
    const CoaxialContactRecord& r = rec[n + e];
    if (!(w.mid_k[e] > 0.0) || r.outer < 0 || !(w.samples_mid[e].contact_stiffness > 0.0)) continue;
    react(cm, cs, cw, k, r, w.mid_n[e], 0.5 * (s.v[e] + s.v[e + 1]), w.mid_f0[e], w.mid_k[e] * dt,
          w.mid_d[e], w.mid_cf[e], 0.5 * (m.ei[e] + m.ei[e + 1]), 0.5 * (mpl[e] + mpl[e + 1]),
          0.5 * (ea[e] + ea[e + 1]));
  }
}

}  // namespace

void step(const CoaxialModel& cm, CoaxialState& cs, CoaxialWorkspace& cw,
          std::span<const DeviceInput> inputs) noexcept {
  const int nk = cm.size();
  for (int k = 0; k < nk; ++k) {
    std::fill(cw.raw[k].begin(), cw.raw[k].end(), Vec3::Zero());
    std::fill(cw.raw_friction[k].begin(), cw.raw_friction[k].end(), Vec3::Zero());
    std::fill(cw.ratio[k].begin(), cw.ratio[k].end(), 0.0);
    std::fill(cw.ratio_friction[k].begin(), cw.ratio_friction[k].end(), 0.0);
    cs.device[k] = DeviceContactReport{};
  }
  for (int k = 0; k < nk; ++k) {
    const Model& m = cm.models[k];
    State& s = cs.s[k];
    const int n = m.n_nodes;
    const DeviceInput in = k < static_cast<int>(inputs.size()) ? inputs[k] : s.input;
    double fr = 0.0;
    for (int i = 0; i < n; ++i) {
      const Vec3 r = cs.reaction[k][i] + cs.reaction_friction[k][i];
      s.f_applied[i] = cs.f_user[k][i] + r;
      fr += r.norm();
    }
    cs.device[k].f_reaction = fr;
    if (k > 0) {
      // the hints carry element ids to the composite lumen (its own hints live in the state)
      for (int i = 0; i < n; ++i) s.hints[i] = i;
      for (int e = 0; e + 1 < n; ++e) s.hints_mid[e] = n + e;
      cm.lumens[k]->bind(&cm, &cs, &cw, accepted_insertion(m, s, in));
    }
    step(m, s, cw.w[k], in);
    if (k > 0) {
      cm.lumens[k]->bind(nullptr, nullptr, nullptr, 0.0);
      collect_reaction(cm, cs, cw, k);
    }
  }
  // under-relaxed reaction onto the outer rods, for their next step
  for (int k = 0; k + 1 < nk; ++k) {
    for (std::size_t i = 0; i < cs.reaction[k].size(); ++i) {
      if (cw.ratio[k][i] > 0.0) cs.omega[k][i] = 1.0 / (1.0 + kNormalSafety * cw.ratio[k][i]);
      if (cw.ratio_friction[k][i] > 0.0)
        cs.omega_friction[k][i] = 1.0 / (1.0 + kFrictionSafety * cw.ratio_friction[k][i]);
      const double om = cs.omega[k][i];
      const double of = cs.omega_friction[k][i];
      cs.reaction[k][i] = (1.0 - om) * cs.reaction[k][i] + om * cw.raw[k][i];
      cs.reaction_friction[k][i] =
          (1.0 - of) * cs.reaction_friction[k][i] + of * cw.raw_friction[k][i];
    }
  }
}

void feed_to(const CoaxialModel& m, CoaxialState& s, CoaxialWorkspace& w,
             std::span<const DeviceInput> target, double duration) {
  const int nk = m.size();
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / m.models[0].spec.dt)));
  std::vector<DeviceInput> start(static_cast<std::size_t>(nk)), in(start.size());
  for (int k = 0; k < nk; ++k) start[k] = s.s[k].input;
  for (int j = 1; j <= steps; ++j) {
    const double a = static_cast<double>(j) / steps;
    for (int k = 0; k < nk; ++k) {
      in[k] = DeviceInput{start[k].insertion + a * (target[k].insertion - start[k].insertion),
                          start[k].rotation + a * (target[k].rotation - start[k].rotation)};
    }
    step(m, s, w, in);
  }
}

CoaxialStepReport report_of(const CoaxialState& s) noexcept {
  CoaxialStepReport r;
  r.n = std::min(static_cast<int>(s.s.size()), kMaxSetInstruments);
  for (int k = 0; k < r.n; ++k) {
    r.instrument[k] = s.s[k].report;
    r.device[k] = s.device[k];
  }
  return r;
}

std::vector<CoaxialStepReport> simulate(const CoaxialModel& m,
                                        const std::vector<Trajectory>& trajectories,
                                        const SimulateOptions& opt) {
  const int nk = m.size();
  if (static_cast<int>(trajectories.size()) != nk) {
    throw std::invalid_argument("simulate: " + std::to_string(trajectories.size()) +
                                " trajectories for a set of " + std::to_string(nk) +
                                " instruments");
  }
  double t0 = 0.0, t1 = 0.0;
  for (int k = 0; k < nk; ++k) {
    validate(trajectories[k]);
    t0 = k == 0 ? trajectories[k].t.front() : std::min(t0, trajectories[k].t.front());
    t1 = k == 0 ? trajectories[k].t.back() : std::max(t1, trajectories[k].t.back());
  }
  const double dt = m.models[0].spec.dt;
  const long long n_steps = simulate_step_count(t1 - t0, dt);
  CoaxialState s = make_coaxial_state(m);
  CoaxialWorkspace w = make_coaxial_workspace(m);
  std::vector<DeviceInput> in(static_cast<std::size_t>(nk));
  bool inside = false;
  double deepest = 0.0;
  for (int k = 0; k < nk; ++k) {
    in[k] = trajectories[k].at(t0);
    inside = inside || in[k].insertion > 0.0 || in[k].rotation != 0.0;
    deepest = std::max(deepest, in[k].insertion);
  }
  if (inside) {
    const double feed_speed = 0.02;  // [m/s] slow enough to stay quasi-static
    feed_to(m, s, w, in, std::max(0.1, deepest / feed_speed));
    feed_to(m, s, w, in, 0.2);
  }
  for (State& sk : s.s) set_time(sk, t0);
  const int every = std::max(1, opt.record_every);
  std::vector<CoaxialStepReport> out;
  out.reserve(static_cast<std::size_t>(n_steps / every + 1));
  const long long progress_every = std::max<long long>(1, n_steps / 200);
  for (long long j = 1; j <= n_steps; ++j) {
    const double t = t0 + static_cast<double>(j) * dt;
    for (int k = 0; k < nk; ++k) in[k] = trajectories[k].at(t);
    step(m, s, w, in);
    if (j % every == 0) out.push_back(report_of(s));
    if (opt.progress && j % progress_every == 0) opt.progress(static_cast<double>(j) / n_steps);
  }
  if (opt.progress) opt.progress(1.0);
  return out;
}

}  // namespace af
