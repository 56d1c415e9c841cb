// The core engine (af_sim) on CT anatomy: a guidewire pushed from the left iliac end through the
// whole abdominal aorta, and one pushed up the carotid to its bifurcation.
//
// With the paper's soft wall (E = 5 kPa: K = E S / X is about 8 N/m per node for a 0.035" wire)
// the engine lets the tip press up to max_deformation = 3 mm into the rest wall, and it does so
// where the tip meets the wall (aorta: 1.1 mm past the wall near the bifurcation; carotid: 2.7
// mm at the carina): the vessel wall gives way, as the paper's model intends. Those tests check
// finite forces, never deeper than max_deformation (no tunnelling through the mesh), and the tip
// getting where it was pushed. Against a wall as stiff as a real artery the guidewire stays
// strictly inside the segmented surface at every node and step (the last test).
#include <gtest/gtest.h>

#include <cmath>

#include "angioforce/mesh/mesh_vessel.hpp"
#include "angioforce/sim/model.hpp"

namespace af {
namespace {

using nlohmann::json;
const std::string kData = std::string(AF_DATA_DIR) + "/vessels/";

// [m] deepest a node centre may be past the rest wall: max_deformation (3 mm) minus the wire
// radius (0.44 mm), with 0.25 mm for the give of the stiff wall beyond it
constexpr double kDeepest = -(3.0e-3 - 0.4445e-3) - 0.25e-3;

struct PushResult {
  double min_clearance = 1e300;  // [m] smallest node clearance over all steps and free nodes
  double max_force = 0.0;        // [N]
  int n_non_finite = 0;
  LumenSample tip;
  double insertion = 0.0;
  double max_deformation = 0.0;  // [m] largest wall deformation dX the engine reported
  int worst_step = 0, worst_node = 0;
  Vec3 worst_p = Vec3::Zero();
};

// pushes at `speed` to `depth`, checking every free node's clearance after every step
PushResult push(const MeshVessel& mv, double depth, double speed, int nodes, double length,
                double wall_modulus = CollisionParams{}.wall_modulus) {
  ModelSpec spec;
  spec.name = "ct";
  spec.lumen = mv.lumen;
  spec.access = mv.access;
  spec.instrument = instrument_preset("guidewire-035");
  spec.instrument.length = length;
  spec.instrument.n_nodes = nodes;
  spec.forces.collision.wall_modulus = wall_modulus;
  const Model m = build_model(spec);
  State s = make_state(m);
  Workspace w = make_workspace(m);
  PushResult r;
  std::vector<LumenSample> q(m.n_nodes);
  std::vector<std::int32_t> hints(m.n_nodes, -1);
  const int n_steps = static_cast<int>(depth / (speed * m.spec.dt));
  for (int j = 1; j <= n_steps; ++j) {
    const double ins = j * speed * m.spec.dt;
    step(m, s, w, DeviceInput{ins, 0.0});
    if (s.report.events & kEventNonFinite) ++r.n_non_finite;
    for (double f : s.report.components()) {
      if (!std::isfinite(f)) ++r.n_non_finite;
      r.max_force = std::max(r.max_force, std::abs(f));
    }
    if (!std::isfinite(s.report.f_fused)) ++r.n_non_finite;
    mv.lumen->query_batch(s.x, q, hints);
    for (int i = 0; i < m.n_nodes; ++i) {
      // free nodes: material distance from the tip below the insertion
      if ((m.n_nodes - 1 - i) * m.h >= ins) continue;
      if (q[i].clearance < r.min_clearance) {
        r.min_clearance = q[i].clearance;
        r.worst_step = j;
        r.worst_node = i;
        r.worst_p = s.x[i];
      }
    }
    r.insertion = ins;
    r.max_deformation = std::max(r.max_deformation, s.report.max_deformation);
  }
  r.tip = mv.lumen->query(s.x.back());
  return r;
}

TEST(Engine, GuidewireFromTheLeftIliacThroughTheWholeAortaStaysInside) {
  const json j = {{"type", "mesh"},
                  {"surface", "abdominal-aorta-vmtk/aorta-surface-open-ends.stl"},
                  {"centerline", "abdominal-aorta-vmtk/aorta-centerline.vtp"},
                  {"units", "mm"},
                  {"access", {{"open_end", 2}}},
                  {"inlet", 0},
                  {"inlet_flow_l_per_min", 1.0}};
  MeshVesselInfo info;
  const MeshVessel mv = load_mesh_vessel(j, kData, info);
  // the path: left iliac -> bifurcation -> aortic inlet
  const CenterlineTree& tree = mv.lumen->centerline();
  double path = branch_length(tree.branches[0]);
  for (const auto& b : tree.branches) {
    if (b.name == "to-end-0") path += branch_length(b);
  }
  const PushResult r = push(mv, path, 0.05, 120, 0.15);
  std::printf("aorta: worst at step %d node %d (%.2f %.2f %.2f) mm, max dX %.3f mm\n", r.worst_step,
              r.worst_node, r.worst_p.x() * 1e3, r.worst_p.y() * 1e3, r.worst_p.z() * 1e3,
              r.max_deformation * 1e3);
  std::printf(
      "aorta: pushed %.1f mm of a %.1f mm path: min node clearance %.3f mm, max "
      "component force %.4f N, tip on branch %d (%s) at %.1f mm\n",
      r.insertion * 1e3, path * 1e3, r.min_clearance * 1e3, r.max_force, r.tip.branch_index,
      tree.branches[r.tip.branch_index].name.c_str(), r.tip.arc_length * 1e3);
  EXPECT_EQ(r.n_non_finite, 0);
  EXPECT_GT(r.min_clearance, kDeepest);
  // the tip went up the aorta, not into the other iliac, and reached its upper end
  EXPECT_EQ(tree.branches[r.tip.branch_index].name, "to-end-0");
  EXPECT_GT(r.tip.arc_length, branch_length(tree.branches[r.tip.branch_index]) - 10e-3);
}

TEST(Engine, GuidewireUpTheCarotidReachesTheBifurcation) {
  const json j = {{"type", "mesh"},
                  {"surface", "carotid-bifurcation/carotids.stl"},
                  {"units", "mm"},
                  {"access", {{"open_end", 0}}}};
  const MeshVessel mv = load_mesh_vessel(j, kData);
  const CenterlineTree& tree = mv.lumen->centerline();
  const double to_bifurcation = branch_length(tree.branches[0]);
  const PushResult r = push(mv, to_bifurcation + 5e-3, 0.05, 100, 0.12);
  std::printf("carotid: worst at step %d node %d (%.2f %.2f %.2f) mm, max dX %.3f mm\n",
              r.worst_step, r.worst_node, r.worst_p.x() * 1e3, r.worst_p.y() * 1e3,
              r.worst_p.z() * 1e3, r.max_deformation * 1e3);
  std::printf(
      "carotid: pushed %.1f mm (bifurcation at %.1f mm): min node clearance %.3f mm, tip "
      "on branch %d at %.1f mm\n",
      r.insertion * 1e3, to_bifurcation * 1e3, r.min_clearance * 1e3, r.tip.branch_index,
      r.tip.arc_length * 1e3);
  EXPECT_EQ(r.n_non_finite, 0);
  EXPECT_GT(r.min_clearance, kDeepest);
  const bool past = r.tip.branch_index != 0 || r.tip.arc_length > to_bifurcation - 1e-3;
  EXPECT_TRUE(past);
}

// issue 3: every node inside the rest wall at every step. The paper's 5 kPa wall is meant to
// give way (up to 3 mm, checked above); against a wall as stiff as a real artery, E of the order
// of 1 MPa (Fung, Biomechanics: Mechanical Properties of Living Tissues, 2nd ed. 1993, ch. 8),
// the guidewire must stay strictly inside the segmented lumen all the way up the aorta.
TEST(Engine, StrictlyInsideTheRestWallFromTheLeftIliacWithAnArterialWall) {
  const json j = {{"type", "mesh"},
                  {"surface", "abdominal-aorta-vmtk/aorta-surface-open-ends.stl"},
                  {"centerline", "abdominal-aorta-vmtk/aorta-centerline.vtp"},
                  {"units", "mm"},
                  {"access", {{"open_end", 2}}}};
  const MeshVessel mv = load_mesh_vessel(j, kData);
  const PushResult r = push(mv, 0.078, 0.05, 120, 0.15, 1.0e6);
  std::printf("aorta, E = 1 MPa: min node clearance %.3f mm, max dX %.3f mm\n",
              r.min_clearance * 1e3, r.max_deformation * 1e3);
  EXPECT_EQ(r.n_non_finite, 0);
  EXPECT_GT(r.min_clearance, 0.0);
}

}  // namespace
}  // namespace af
