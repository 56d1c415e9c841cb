// What the proximal reaction is made of: the axial share of each force component the implicit
// step applied to the free nodes (docs/physics.md "What the hand feels"). It mirrors the external
// forces in the momentum balance of step.cpp, term by term.
#include "angioforce/sim/model.hpp"
#include "sim_internal.hpp"

namespace af::detail {

void calc_proximal_parts(const Model& m, const State& s, const Workspace& w, int first_free,
                         StepReport& rep) noexcept {
  const Vec3& d = m.spec.access.direction;
  const double dt = m.spec.dt;
  rep.proximal_parts.fill(0.0);
  rep.proximal_motion_parts.fill(0.0);
  for (int i = first_free; i < m.n_nodes; ++i) {
    const Vec3& v = s.v[i];
    // collision: spring (start-of-step force plus the implicit increment K dx) and damping
    if (w.contact_k[i] > 0.0) {
      const Vec3& nn = w.contact_n[i];
      const double vn = nn.dot(v);
      const double spring = w.contact_f0[i] - w.contact_k[i] * dt * vn;
      const double damping = -w.contact_d[i] * vn;
      rep.proximal_parts[0] -= (spring + damping) * nn.dot(d);
      rep.proximal_motion_parts[0] -= damping * nn.dot(d);
      // friction: regularized Coulomb against the tangential velocity, all of it motion
      const double ff = -w.friction_c[i] * (v - vn * nn).dot(d);
      rep.proximal_parts[1] -= ff;
      rep.proximal_motion_parts[1] -= ff;
    }
    // blood flow: a static push along the flow
    if (m.spec.apply_flow_forces) rep.proximal_parts[2] -= w.blood_f[i] * w.blood_dir[i].dot(d);
    // viscous drag k eta l (v_blood - v): the rod's own velocity is the motion share
    const double drag_flow = w.viscous_c[i] * w.blood_v[i].dot(d);
    const double drag_motion = -w.viscous_c[i] * v.dot(d);
    rep.proximal_parts[3] -= drag_flow + drag_motion;
    rep.proximal_motion_parts[3] -= drag_motion;
  }
}

}  // namespace af::detail
