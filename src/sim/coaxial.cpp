// Coaxial instrument sets (docs/physics.md §8): each instrument runs the single-rod step's stages
// up to its assembly; an inner rod's lumen is composite (the outer rods' centerlines over their
// covered length, the vessel beyond); then the free rows of the whole set are solved as one
// profile system in which each device contact couples the inner's nodes to the outer's segment
// (with contacts switched on within the step and friction at the solved speed), and each rod
// finishes its step.
#include "angioforce/sim/coaxial.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <sstream>
#include <stdexcept>

#include "band_solver.hpp"
#include "sim_internal.hpp"

namespace af {

namespace {

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument(msg); }

// joint nodes further apart than this in the path-length order are not coupled implicitly (the
// profile's storage is sized for it); such a contact is applied explicitly (never seen in the
// tests: the nearest place on the outer lies at the same path length)
constexpr int kMaxBandNodes = 24;

// the friction between devices is linearized at the start-of-step sliding speed; where the joint
// solve's speed makes that linear force exceed mu F by this factor, the coefficient is taken at
// the solved speed and the set solved again (a wire pulled from rest at 0.1 m/s would otherwise
// be held by the stick regime's coefficient mu F / v0 for a step: 1000 times mu F). The loop
// (these and the contacts switched on or off) runs at most kJointSolves solves
constexpr double kFrictionExcess = 10.0;
constexpr int kJointSolves = 6;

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
    cs.records.emplace_back(2 * nn - 1);
    cs.vessel_hints.emplace_back(2 * nn - 1, -1);
  }
  cs.device.resize(m.models.size());
  return cs;
}

CoaxialWorkspace make_coaxial_workspace(const CoaxialModel& m) {
  CoaxialWorkspace cw;
  std::size_t most = 0, total = 0, elements = 0;
  for (const Model& mk : m.models) {
    const auto nn = static_cast<std::size_t>(mk.n_nodes);
    cw.w.push_back(make_workspace(mk));
    cw.global.emplace_back(nn, -1);
    most = std::max(most, 2 * nn - 1);
    total += nn;
    elements += 2 * nn - 1;
  }
  cw.insertion.assign(m.models.size(), 0.0);
  cw.q_pts.assign(most, Vec3::Zero());
  cw.q_out.resize(most);
  cw.q_hint.assign(most, -1);
  cw.q_index.assign(most, 0);
  cw.g_inst.assign(total + 1, -1);
  cw.g_node.assign(total + 1, 0);
  cw.g_first.assign(total + 1, 0);
  cw.row_off.assign(3 * total, 0);
  // a row reaches back at most kMaxBandNodes joint nodes (the couplings are checked; a rod's own
  // band reaches two of its nodes back, with the other rods' nodes between them)
  cw.sky.assign(3 * total * 3 * (static_cast<std::size_t>(kMaxBandNodes) + 1), 0.0);
  cw.rhs.assign(3 * total, 0.0);
  cw.couplings.resize(elements);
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
        const double qo = w_->insertion[o];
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

// the inner rods' contact elements against an outer lumen, linearized: the block of each
// element, in the inner rod's own matrix already, couples it to the outer's segment as well
void collect_couplings(const CoaxialModel& cm, const CoaxialState& cs, CoaxialWorkspace& cw, int k,
                       const detail::SplitStep& sp) noexcept {
  const Model& m = cm.models[k];
  const Workspace& w = cw.w[k];
  const int n = m.n_nodes;
  const double dt = m.spec.dt;
  const std::vector<CoaxialContactRecord>& rec = cs.records[k];
  const State& s = cs.s[k];
  auto add = [&](const CoaxialContactRecord& r, int na, int i0, const Vec3& nn, double f0,
                 double kc, double damping, double cf, double r_spin, double omega) {
    const double spin2 = (r_spin * omega) * (r_spin * omega);
    CoaxialCoupling& c = cw.couplings[cw.n_couplings++];
    c.inner = k;
    c.outer = r.outer;
    c.na = na;
    c.ia[0] = i0;
    c.ia[1] = i0 + 1;
    c.sa[0] = na == 1 ? 1.0 : 0.5;
    c.sa[1] = na == 1 ? 0.0 : 0.5;
    c.jb[0] = r.seg;
    c.jb[1] = r.seg + 1;
    c.pb[0] = 1.0 - r.t;
    c.pb[1] = r.t;
    const Mat3 nnt = nn * nn.transpose();
    c.b0 = (kc + damping / dt) * nnt + (cf / dt) * (Mat3::Identity() - nnt);
    c.cf0 = cf;
    c.cf = cf;
    c.mu = cm.spec.device.mu;
    c.spin2 = spin2;
    c.n = nn;
    c.f0 = f0 * nn;
    c.k_dt = kc * dt;
    c.joint = true;
    c.own = true;
    c.active = true;
    c.gap0 = 0.0;
    return &c;
  };
  // an element inside the outer's lumen but not touching its wall at the start of the step: a
  // candidate the joint solve switches on when it would end the step in the wall
  auto candidate = [&](const CoaxialContactRecord& r, int na, int i0, const LumenSample& ls,
                       double r_el, double len, double omega) {
    const double gap0 = r_el - ls.clearance;  // [m] deformation at the start (<= 0)
    CoaxialCoupling* c =
        add(r, na, i0, ls.n_wall, 0.0, ls.contact_stiffness * len, 0.0, 0.0, r_el, omega);
    c->own = false;
    c->active = false;
    c->gap0 = gap0;
    c->f0 = (c->k_dt / dt) * gap0 * ls.n_wall;  // the spring's (negative) value: K gap0 n
  };
  for (int i = sp.k; i < n; ++i) {
    if (rec[i].outer < 0 || !(w.samples[i].contact_stiffness > 0.0)) continue;
    if (!(w.contact_k[i] > 0.0)) {
      double len = (i + 1 < n ? m.edge_len[i] / 6.0 : 0.0);
      len += (i > sp.k ? m.edge_len[i - 1] / 6.0 : 0.5 * m.edge_len[i - 1]);
      candidate(rec[i], 1, i, w.samples[i], m.radius[i], len,
                0.5 * (s.twist_rate[std::max(0, i - 1)] + s.twist_rate[std::min(n - 2, i)]));
      continue;
    }
    add(rec[i], 1, i, w.contact_n[i], w.contact_f0[i], w.contact_k[i], w.contact_d[i],
        w.friction_c[i], m.radius[i],
        0.5 * (s.twist_rate[std::max(0, i - 1)] + s.twist_rate[std::min(n - 2, i)]));
  }
  for (int e = sp.k; e + 1 < n; ++e) {
    const CoaxialContactRecord& r = rec[n + e];
    if (r.outer < 0 || !(w.samples_mid[e].contact_stiffness > 0.0)) continue;
    if (!(w.mid_k[e] > 0.0)) {
      if (w.samples_mid[e].clearance > 1e29) continue;  // not queried: far from any wall
      candidate(r, 2, e, w.samples_mid[e], 0.5 * (m.radius[e] + m.radius[e + 1]),
                4.0 * m.edge_len[e] / 6.0, s.twist_rate[e]);
      continue;
    }
    add(r, 2, e, w.mid_n[e], w.mid_f0[e], w.mid_k[e], w.mid_d[e], w.mid_cf[e],
        0.5 * (m.radius[e] + m.radius[e + 1]), s.twist_rate[e]);
  }
}

// every free node of the set in order of path length from the access point (ties: outer
// first), and each joint node's first coupled one (the profile of the lower triangle)
void order_nodes(const CoaxialModel& cm, CoaxialWorkspace& cw,
                 std::span<const detail::SplitStep> sp) noexcept {
  const int nk = cm.size();
  std::array<int, kMaxSetInstruments> next{};
  int g = 0;
  for (int k = 0; k < nk; ++k) {
    std::fill(cw.global[k].begin(), cw.global[k].end(), -1);
    next[k] = sp[k].k;
  }
  for (;;) {
    int best = -1;
    double a_best = 0.0;
    for (int k = 0; k < nk; ++k) {
      const Model& m = cm.models[k];
      if (next[k] >= m.n_nodes) continue;
      const double a = sp[k].q - m.u[next[k]];
      if (best < 0 || a < a_best) {
        best = k;
        a_best = a;
      }
    }
    if (best < 0) break;
    cw.global[best][next[best]] = g;
    cw.g_inst[g] = best;
    cw.g_node[g] = next[best];
    ++next[best];
    ++g;
  }
  cw.g_inst[g] = -1;  // end mark
  for (int j = 0; j < g; ++j) {
    // a rod's own band: its nodes i - 1 and i - 2
    const int k = cw.g_inst[j];
    const int i = cw.g_node[j];
    int first = j;
    for (const int d : {1, 2}) {
      if (i - d >= sp[k].k) first = std::min(first, cw.global[k][i - d]);
    }
    cw.g_first[j] = first;
  }
}

// joint index count (the end mark of order_nodes)
int joint_count(const CoaxialWorkspace& cw) noexcept {
  int g = 0;
  while (cw.g_inst[g] >= 0) ++g;
  return g;
}

// the element's joint nodes: inner ones, then outer ones (-1: none)
inline void coupling_nodes(const CoaxialWorkspace& cw, const CoaxialCoupling& c,
                           std::array<int, 4>& g) noexcept {
  g[0] = cw.global[c.inner][c.ia[0]];
  g[1] = c.na == 2 ? cw.global[c.inner][c.ia[1]] : -1;
  g[2] = cw.global[c.outer][c.jb[0]];
  g[3] = cw.global[c.outer][c.jb[1]];
}

// the profile entry (r, col) with col <= r, inside the profile
inline double& sky_at(CoaxialWorkspace& cw, int r, int col) noexcept {
  const int f = 3 * cw.g_first[r / 3];
  return cw.sky[static_cast<std::size_t>(cw.row_off[r] + (col - f))];
}

// adds the 3x3 block blk at joint nodes (gr, gc), gr >= gc (the lower triangle; for gr == gc
// its lower triangle)
inline void add_block(CoaxialWorkspace& cw, int gr, int gc, const Mat3& blk) noexcept {
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (gr == gc && b > a) continue;
      sky_at(cw, 3 * gr + a, 3 * gc + b) += blk(a, b);
    }
  }
}

// L L^T of the profile in place (rows stored contiguously from their first column); false when
// a pivot is not positive
bool sky_cholesky(CoaxialWorkspace& cw, int nr) noexcept {
  for (int r = 0; r < nr; ++r) {
    const int fr = 3 * cw.g_first[r / 3];
    double* row_r = cw.sky.data() + cw.row_off[r] - fr;  // index by column
    for (int col = fr; col <= r; ++col) {
      const int fc = 3 * cw.g_first[col / 3];
      const double* row_c = cw.sky.data() + cw.row_off[col] - fc;
      const int lo = std::max(fr, fc);
      double sum = row_r[col];
      for (int p = lo; p < col; ++p) sum -= row_r[p] * row_c[p];
      if (col < r) {
        row_r[col] = sum / row_c[col];
      } else {
        if (!(sum > 0.0)) return false;
        row_r[col] = std::sqrt(sum);
      }
    }
  }
  return true;
}

void sky_solve(CoaxialWorkspace& cw, int nr) noexcept {
  double* x = cw.rhs.data();
  for (int r = 0; r < nr; ++r) {
    const int fr = 3 * cw.g_first[r / 3];
    const double* row = cw.sky.data() + cw.row_off[r] - fr;
    double sum = x[r];
    for (int p = fr; p < r; ++p) sum -= row[p] * x[p];
    x[r] = sum / row[r];
  }
  for (int r = nr - 1; r >= 0; --r) {
    const int fr = 3 * cw.g_first[r / 3];
    const double* row = cw.sky.data() + cw.row_off[r] - fr;
    x[r] /= row[r];
    const double xr = x[r];
    for (int p = fr; p < r; ++p) x[p] -= row[p] * xr;
  }
}

// the velocity a coupling's weights give from the increments dx of rod k at nodes idx
inline Vec3 weighted_dx(const Workspace& w, const int* idx, const double* wt, int cnt) noexcept {
  Vec3 v = Vec3::Zero();
  for (int p = 0; p < cnt; ++p) {
    v += wt[p] * Vec3(w.dx[3 * idx[p]], w.dx[3 * idx[p] + 1], w.dx[3 * idx[p] + 2]);
  }
  return v;
}

enum class JointSolve { kSolved, kTooWide, kNotPositive };

// the profile of the set's joint matrix: its order, each row's first column, the storage
bool plan_joint(const CoaxialModel& cm, CoaxialWorkspace& cw, std::span<const detail::SplitStep> sp,
                int& ng) noexcept {
  order_nodes(cm, cw, sp);
  ng = joint_count(cw);
  // couplings widen the profile; those too far apart are applied explicitly
  for (int ci = 0; ci < cw.n_couplings; ++ci) {
    CoaxialCoupling& c = cw.couplings[ci];
    std::array<int, 4> g{};
    coupling_nodes(cw, c, g);
    int lo = ng, hi = -1;
    for (const int x : g) {
      if (x < 0) continue;
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
    c.joint = lo <= hi && g[0] >= 0 && g[2] >= 0 && g[3] >= 0 && hi - lo < kMaxBandNodes;
    if (!c.joint) continue;
    for (const int x : g) {
      if (x >= 0) cw.g_first[x] = std::min(cw.g_first[x], lo);
    }
  }
  std::int64_t off = 0;
  for (int r = 0; r < 3 * ng; ++r) {
    cw.row_off[r] = off;
    off += r - 3 * cw.g_first[r / 3] + 1;
  }
  cw.sky_used = off;
  return off <= static_cast<std::int64_t>(cw.sky.size());
}

// the joint matrix and right-hand side from each rod's band and the couplings (with their
// current friction coefficient)
void assemble_joint(const CoaxialModel& cm, CoaxialWorkspace& cw,
                    std::span<const detail::SplitStep> sp) noexcept {
  const int nk = cm.size();
  std::fill(cw.sky.begin(), cw.sky.begin() + cw.sky_used, 0.0);
  // each rod's band and right-hand side, its sheath's known increments eliminated
  for (int k = 0; k < nk; ++k) {
    const Model& m = cm.models[k];
    Workspace& w = cw.w[k];
    const int n = m.n_nodes;
    const int kf = sp[k].k;
    if (kf >= n) continue;
    const detail::BlockBand a{w.band.data(), n};
    const std::vector<std::int32_t>& gl = cw.global[k];
    for (int i = kf; i < n; ++i) {
      const int gi = gl[i];
      add_block(cw, gi, gi, a.d(i));
      if (i + 1 < n) add_block(cw, gl[i + 1], gi, a.b(i));
      if (i + 2 < n) add_block(cw, gl[i + 2], gi, Mat3(a.c(i).asDiagonal()));
      for (int c = 0; c < 3; ++c) cw.rhs[3 * gi + c] = w.rhs[3 * i + c];
    }
    auto rhs = [&](int i) { return Eigen::Map<Vec3>(cw.rhs.data() + 3 * gl[i]); };
    auto dx = [&](int i) { return Eigen::Map<const Vec3>(w.dx.data() + 3 * i); };
    if (kf >= 1) rhs(kf).noalias() -= a.b(kf - 1) * dx(kf - 1);
    if (kf >= 2) rhs(kf) -= a.c(kf - 2).cwiseProduct(dx(kf - 2));
    if (kf >= 1 && kf + 1 < n) rhs(kf + 1) -= a.c(kf - 1).cwiseProduct(dx(kf - 1));
  }
  // the couplings: the outer's segment joins the element's block (the inner's own share is in
  // its matrix already), its start-of-step spring reacts on the outer, and the wall velocity's
  // share of the inner's right-hand side is now the outer's unknown increment
  for (int ci = 0; ci < cw.n_couplings; ++ci) {
    const CoaxialCoupling& c = cw.couplings[ci];
    if (!c.active) continue;
    const Workspace& wi = cw.w[c.inner];
    const double dt = cm.models[c.inner].spec.dt;
    for (int q = 0; q < 2; ++q) {
      const int go = cw.global[c.outer][c.jb[q]];
      if (go < 0) continue;
      for (int c3 = 0; c3 < 3; ++c3) cw.rhs[3 * go + c3] -= c.pb[q] * c.f0[c3];
    }
    if (!c.joint) continue;
    const Mat3 nnt = c.n * c.n.transpose();
    // the inner's right-hand side held (D n n^T + c_f (I - n n^T)) v_wall (its start-of-step
    // coefficients): the joint matrix carries it through the outer's increments instead
    const Vec3& vw =
        c.na == 1 ? wi.samples[c.ia[0]].wall_velocity : wi.samples_mid[c.ia[0]].wall_velocity;
    const Vec3 f_wall = c.own ? Vec3((c.b0 - (c.k_dt / dt) * nnt) * vw * dt) : Vec3(-c.f0);
    const Mat3 b = c.block(dt);
    // and its own block: the friction coefficient's change since the rod's assembly (a
    // candidate's whole block: the rod's step did not see it)
    const Mat3 db = c.own ? Mat3(((c.cf - c.cf0) / dt) * (Mat3::Identity() - nnt)) : b;
    for (int p = 0; p < c.na; ++p) {
      const int gi = cw.global[c.inner][c.ia[p]];
      for (int c3 = 0; c3 < 3; ++c3) cw.rhs[3 * gi + c3] -= c.sa[p] * f_wall[c3];
      if (c.own && c.cf == c.cf0) continue;
      for (int p2 = 0; p2 <= p; ++p2) {
        add_block(cw, gi, cw.global[c.inner][c.ia[p2]], (c.sa[p] * c.sa[p2]) * db);
      }
    }
    for (int q = 0; q < 2; ++q) {
      const int go = cw.global[c.outer][c.jb[q]];
      for (int q2 = 0; q2 <= q; ++q2) {
        const int go2 = cw.global[c.outer][c.jb[q2]];
        add_block(cw, go, go2, (c.pb[q] * c.pb[q2]) * b);
      }
      for (int p = 0; p < c.na; ++p) {
        const int gi = cw.global[c.inner][c.ia[p]];
        const Mat3 blk = (-c.sa[p] * c.pb[q]) * b;
        if (gi > go) {
          add_block(cw, gi, go, blk);
        } else {
          add_block(cw, go, gi, blk);  // symmetric: B^T == B
        }
      }
    }
  }
}

// after a solve: candidates that would end the step in the wall switch on, switched-on ones that
// would pull switch off, and where the linear friction force exceeds the Coulomb bound the
// regularized coefficient mu F / sqrt(s^2 + v0^2) is taken at the sliding speed s the solve gave;
// true when anything changed, and only then are the changes kept
bool revise_couplings(const CoaxialModel& cm, CoaxialWorkspace& cw) noexcept {
  bool changed = false;
  for (int pass = 0; pass < 2; ++pass) {
    for (int ci = 0; ci < cw.n_couplings; ++ci) {
      CoaxialCoupling& c = cw.couplings[ci];
      if (!c.joint) continue;
      const Model& mi = cm.models[c.inner];
      const double dt = mi.spec.dt;
      const Vec3 d =
          weighted_dx(cw.w[c.inner], c.ia, c.sa, c.na) - weighted_dx(cw.w[c.outer], c.jb, c.pb, 2);
      double fn = c.f0.norm();  // the step's normal force: start-of-step spring
      if (!c.own) {
        const double pen = c.gap0 - c.n.dot(d);  // [m] deformation at the end of the step
        const bool on = pen > 0.0;
        if (on != c.active) {
          changed = true;
          if (pass == 1) c.active = on;
        }
        fn = (c.k_dt / dt) * std::max(0.0, pen);
      }
      if (!c.active || !(c.mu > 0.0)) continue;
      const Vec3 rel = d / dt;
      const Vec3 vt = rel - c.n.dot(rel) * c.n;
      const double v0 = mi.spec.forces.friction.stick_velocity;
      const double ve = std::sqrt(vt.squaredNorm() + c.spin2 + v0 * v0);
      // redone only where the linearized force exceeds the Coulomb bound by kFrictionExcess:
      // the coefficient only falls within a step, so the loop ends (where it stays below the
      // bound the force is the regularized law's at a nearby speed)
      const bool fresh = !c.own && c.cf == 0.0;  // just switched on: its first coefficient
      if (fresh || c.cf * vt.norm() > kFrictionExcess * c.mu * fn) {
        changed = true;
        if (pass == 1) c.cf = c.mu * fn / ve;
      }
    }
    if (!changed) break;
  }
  return changed;
}

// assembles the set's free rows as one system, solves it and writes each rod's w.dx; the
// friction's linearization is redone at the solved sliding speed until it settles
JointSolve solve_joint(const CoaxialModel& cm, CoaxialWorkspace& cw,
                       std::span<detail::SplitStep> sp) noexcept {
  int ng = 0;
  if (!plan_joint(cm, cw, sp, ng)) return JointSolve::kTooWide;
  for (int it = 0;; ++it) {
    assemble_joint(cm, cw, sp);
    if (!sky_cholesky(cw, 3 * ng)) return JointSolve::kNotPositive;
    sky_solve(cw, 3 * ng);
    for (int g = 0; g < ng; ++g) {
      Workspace& w = cw.w[cw.g_inst[g]];
      const int i = cw.g_node[g];
      for (int c3 = 0; c3 < 3; ++c3) w.dx[3 * i + c3] = cw.rhs[3 * g + c3];
    }
    if (it + 1 >= kJointSolves || !revise_couplings(cm, cw)) break;
  }
  // the inner rods' elements carry the coefficient the solve used (integration, twist, report)
  for (int ci = 0; ci < cw.n_couplings; ++ci) {
    const CoaxialCoupling& c = cw.couplings[ci];
    if (!c.joint || !c.active) continue;
    Workspace& wi = cw.w[c.inner];
    if (c.na == 1) {
      const int i = c.ia[0];
      wi.friction_c[i] = c.cf;
      if (!c.own) {
        wi.contact_k[i] = c.k_dt / cm.models[c.inner].spec.dt;
        wi.contact_n[i] = c.n;
        wi.contact_f0[i] = c.n.dot(c.f0);
        wi.contact_d[i] = 0.0;
      }
    } else {
      const int e = c.ia[0];
      wi.mid_cf[e] = c.cf;
      if (!c.own) {
        wi.mid_k[e] = c.k_dt / cm.models[c.inner].spec.dt;
        wi.mid_n[e] = c.n;
        wi.mid_f0[e] = c.n.dot(c.f0);
        wi.mid_d[e] = 0.0;
      }
    }
  }
  return JointSolve::kSolved;
}

// the solve failed to fit: each rod alone, every coupling explicit (the outer feels the inner's
// start-of-step spring, the inner the outer's wall moving at its start-of-step velocity)
bool solve_separately(const CoaxialModel& cm, CoaxialWorkspace& cw,
                      std::span<detail::SplitStep> sp) noexcept {
  for (int ci = 0; ci < cw.n_couplings; ++ci) {
    CoaxialCoupling& c = cw.couplings[ci];
    c.joint = false;
    if (!c.active) continue;
    Workspace& wo = cw.w[c.outer];
    for (int q = 0; q < 2; ++q) {
      for (int c3 = 0; c3 < 3; ++c3) wo.rhs[3 * c.jb[q] + c3] -= c.pb[q] * c.f0[c3];
    }
  }
  bool ok = true;
  for (int k = 0; k < cm.size(); ++k) {
    const Model& m = cm.models[k];
    Workspace& w = cw.w[k];
    const int n = m.n_nodes;
    const int kf = sp[k].k;
    if (kf >= n) continue;
    const detail::BlockBand a{w.band.data(), n};
    auto rhs = [&](int i) { return Eigen::Map<Vec3>(w.rhs.data() + 3 * i); };
    auto dx = [&](int i) { return Eigen::Map<const Vec3>(w.dx.data() + 3 * i); };
    if (kf >= 1) rhs(kf).noalias() -= a.b(kf - 1) * dx(kf - 1);
    if (kf >= 2) rhs(kf) -= a.c(kf - 2).cwiseProduct(dx(kf - 2));
    if (kf >= 1 && kf + 1 < n) rhs(kf + 1) -= a.c(kf - 1).cwiseProduct(dx(kf - 1));
    const detail::BlockBand af{a.node(kf), n - kf};
    if (!detail::block_ldlt(af)) {
      ok = false;
      continue;
    }
    detail::block_ldlt_solve(af, w.rhs.data() + 3 * kf);
    std::copy(w.rhs.begin() + 3 * kf, w.rhs.end(), w.dx.begin() + 3 * kf);
  }
  return ok;
}

// after the solve: the force each coupling applied (the inner's element law on the relative
// motion) onto the outer's nodes, and the inner's element data made to report it
void apply_couplings(const CoaxialModel& cm, CoaxialState& cs, CoaxialWorkspace& cw) noexcept {
  for (int ci = 0; ci < cw.n_couplings; ++ci) {
    const CoaxialCoupling& c = cw.couplings[ci];
    if (!c.active) continue;
    const double dt = cm.models[c.inner].spec.dt;
    Workspace& wi = cw.w[c.inner];
    const Workspace& wo = cw.w[c.outer];
    const Vec3 dxi = weighted_dx(wi, c.ia, c.sa, c.na);
    LumenSample& ls = c.na == 1 ? wi.samples[c.ia[0]] : wi.samples_mid[c.ia[0]];
    Vec3 f;  // [N] on the inner rod
    if (c.joint) {
      const Vec3 dxo = weighted_dx(wo, c.jb, c.pb, 2);
      f = c.f0 - c.block(dt) * (dxi - dxo);
      // the inner's report reads the spring's increment and the wall's velocity: the outer's
      // new one, and the increment of the relative motion
      const Vec3 vo = dxo / dt;
      ls.wall_velocity = vo;
      ls.clearance -= c.n.dot(dxo);
      double& f0 = c.na == 1 ? wi.contact_f0[c.ia[0]] : wi.mid_f0[c.ia[0]];
      f0 += c.k_dt * c.n.dot(vo);
    } else {
      const Mat3 bw = c.b0 - (c.k_dt / dt) * (c.n * c.n.transpose());
      f = c.f0 - c.b0 * dxi + bw * ls.wall_velocity * dt;
    }
    State& so = cs.s[c.outer];
    // the explicit ones gave the outer only their start-of-step spring
    const Vec3 on_outer = c.joint ? Vec3(-f) : Vec3(-c.f0);
    so.f_applied[c.jb[0]] += c.pb[0] * on_outer;
    so.f_applied[c.jb[1]] += c.pb[1] * on_outer;
    const double fn = c.n.dot(f);
    DeviceContactReport& dr = cs.device[c.inner];
    dr.f_normal += std::max(0.0, fn);
    dr.f_friction += (f - fn * c.n).norm();
    ++dr.contacts;
    cs.device[c.outer].f_reaction += on_outer.norm();
  }
}

}  // namespace

void step(const CoaxialModel& cm, CoaxialState& cs, CoaxialWorkspace& cw,
          std::span<const DeviceInput> inputs) noexcept {
  const int nk = cm.size();
  std::array<detail::SplitStep, kMaxSetInstruments> sp{};
  cw.n_couplings = 0;
  for (int k = 0; k < nk; ++k) {
    const Model& m = cm.models[k];
    State& s = cs.s[k];
    const int n = m.n_nodes;
    const DeviceInput in = k < static_cast<int>(inputs.size()) ? inputs[k] : s.input;
    cs.device[k] = DeviceContactReport{};
    for (int i = 0; i < n; ++i) s.f_applied[i] = cs.f_user[k][i];
    cw.insertion[k] = accepted_insertion(m, s, in);
    if (k > 0) {
      // the hints carry element ids to the composite lumen (its own hints live in the state)
      for (int i = 0; i < n; ++i) s.hints[i] = i;
      for (int e = 0; e + 1 < n; ++e) s.hints_mid[e] = n + e;
      cm.lumens[k]->bind(&cm, &cs, &cw, cw.insertion[k]);
    }
    detail::step_before_solve(m, s, cw.w[k], in, sp[k]);
    if (k > 0) {
      cm.lumens[k]->bind(nullptr, nullptr, nullptr, 0.0);
      collect_couplings(cm, cs, cw, k, sp[k]);
    }
  }
  const std::span<detail::SplitStep> sps(sp.data(), static_cast<std::size_t>(nk));
  const JointSolve js = solve_joint(cm, cw, sps);
  bool ok = js == JointSolve::kSolved;
  if (js == JointSolve::kTooWide) ok = solve_separately(cm, cw, sps);
  if (ok) apply_couplings(cm, cs, cw);
  for (int k = 0; k < nk; ++k) {
    sp[k].ok = sp[k].ok && ok;
    detail::step_after_solve(cm.models[k], cs.s[k], cw.w[k], sp[k]);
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
