#pragma once
// What the haptic loop needs of an instrument set besides the coaxial step: the vessel wall's
// largest force over the set and the set's nodes in the snapshot (docs/runtime.md "Instrument
// sets"). Allocation-free, noexcept: called on the haptic thread.
#include "angioforce/runtime/live.hpp"
#include "scene.hpp"

namespace af::detail {

/// The vessel wall's largest normal force and where.
struct WallForce {
  double force = 0.0;      ///< [N]
  Vec3 at = Vec3::Zero();  ///< [m] the node that bears it
};

/// The largest normal force of any node that lies outside the instrument around it (the outer
/// instrument: every node; an inner one: the nodes deeper than the outer one's tip, by insertion
/// minus rest arc length from the tip), i.e. on the vessel wall, not on another device's lumen.
WallForce calc_set_wall_force(const SetScene& set) noexcept;

/// Copies every instrument's node positions and contact forces into `snap.x` /
/// `snap.contact_force`, outer first, and sets n_nodes and each instruments[k].first_node /
/// n_nodes (nodes past kMaxSnapshotNodes are left out).
void copy_set_nodes(const SetScene& set, Snapshot& snap) noexcept;

}  // namespace af::detail
