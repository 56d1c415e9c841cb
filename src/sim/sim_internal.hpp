#pragma once
// Internals shared by the sim sources (not installed).
#include "angioforce/sim/model.hpp"

namespace af::detail {

/// A node leaves the sheath once it is this fraction of its distal edge past the access point
/// (docs/physics.md §2: the clamp is a virtual node at the access point itself).
constexpr double kFreeFraction = 0.1;

/// Distance of node i from the tip along the rod at rest [m].
inline double material_from_tip(const Model& m, int i) noexcept { return m.u[i]; }

/// First node inside the body at `insertion`: nodes [first_free, n) are free, the rest lie
/// in the sheath (or within kFreeFraction of an edge past the access point, on its axis).
/// At least two nodes always stay in the sheath.
int first_free_node(const Model& m, double insertion) noexcept;

/// Straight configuration: every node on the sheath axis at `insertion`, at rest.
void place_in_sheath(const Model& m, State& s, double insertion, double rotation) noexcept;

/// What the stages of one step carry from before the position solve to after it.
struct SplitStep {
  StepReport rep;
  DeviceInput in;   ///< accepted input
  int k = 0;        ///< first free node
  int kq = 0;       ///< first node queried against the lumen
  double q = 0.0;   ///< [m] insertion
  double l0 = 0.0;  ///< [m] distance of the first free node past the access point
  bool ok = true;   ///< false: a solve failed (the step restarts in the sheath)
};

/// `step` in two halves, for a caller that solves the free rows itself (the coaxial step,
/// docs/physics.md §8): the first runs every stage through the assembly, leaving the free rows'
/// block band in w.band and their right-hand side in w.rhs (the sheath's known increments in
/// w.dx, not yet eliminated from it); the caller writes the free nodes' increments into w.dx
/// (and clears sp.ok if its solve failed), then the second runs the stages from the
/// integration on. step_before_solve + (block_ldlt, solve) + step_after_solve == step.
void step_before_solve(const Model& m, State& s, Workspace& w, const DeviceInput& input,
                       SplitStep& sp) noexcept;
void step_after_solve(const Model& m, State& s, Workspace& w, const SplitStep& sp) noexcept;

}  // namespace af::detail
