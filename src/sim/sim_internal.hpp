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

}  // namespace af::detail
