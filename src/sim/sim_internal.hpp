#pragma once
// Internals shared by the sim sources (not installed).
#include "angioforce/sim/model.hpp"

namespace af::detail {

/// Half-bandwidth of the rod system: 3 DOF per node, bending couples nodes two apart.
constexpr int kBand = 8;

/// Distance of node i from the tip along the rod at rest [m].
inline double material_from_tip(const Model& m, int i) noexcept {
  return (m.n_nodes - 1 - i) * m.h;
}

/// First node inside the body at `insertion`: nodes [first_free, n) are free, the rest lie
/// in the sheath. A node exactly at the access point still counts as in the sheath (it is the
/// clamp).
int first_free_node(const Model& m, double insertion) noexcept;

/// Straight configuration: every node on the sheath axis at `insertion`, at rest.
void place_in_sheath(const Model& m, State& s, double insertion, double rotation) noexcept;

/// Fills rep.proximal_parts and rep.proximal_motion_parts from the forces the step applied
/// (the workspace's contact, friction and flow coefficients and the new velocities s.v);
/// `first_free` as first_free_node. Call after the velocities are updated.
void calc_proximal_parts(const Model& m, const State& s, const Workspace& w, int first_free,
                         StepReport& rep) noexcept;

}  // namespace af::detail
