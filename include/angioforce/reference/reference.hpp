#pragma once
/// Independent reference engine: the same scenario as our engine, simulated in MuJoCo 2.2 (C API)
/// as a chain of capsules pushed through a wall of static boxes (paper §IV.B, where Adams plays
/// this role). The model mapping, parameter by parameter, is in docs/reference-engine.md.
///
/// MuJoCo stays a private dependency of af_reference: nothing here includes its headers.
/// Not for the haptic path (allocates, may throw). Two ReferenceSim objects can live in one
/// process; MuJoCo's process-wide error hook is installed once and turns MuJoCo errors into
/// std::runtime_error.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/motion.hpp"
#include "angioforce/sim/model.hpp"

namespace af {

/// How the scenario is discretized and mapped onto MuJoCo. Defaults are those documented in
/// docs/reference-engine.md; every physical parameter comes from the Model.
struct ReferenceOptions {
  int n_segments = 30;  ///< capsules in the chain (2..400)
  /// [m] chain length; <= 0: the trajectory's largest insertion plus `sheath_margin`
  double chain_length = 0.0;
  double sheath_margin = 0.01;  ///< [m] chain kept behind the access point at full insertion
  bool with_wall = true;        ///< false: no vessel wall and no sheath (free chain, for tests)
  int wall_sides = 12;          ///< boxes per ring around the centerline (>= 6)
  /// a capsule touches only the face of each ring whose angular sector holds its centre, as the
  /// paper's element presses the wall along one normal (docs/reference-engine.md); false lets
  /// it touch every face it reaches (a thick instrument then presses ~3 faces of a 12-gon)
  bool one_face_per_capsule = true;
  /// a wall piece shorter than a capsule (a bend's arc is sampled every <= 2 degrees) carries
  /// the stiffness of the rod length it holds: its contacts' K and D are scaled by
  /// piece length / capsule length (docs/reference-engine.md); false gives every piece the full
  /// per-contact K, so a capsule on an arc touching k pieces is ~k times too stiff
  bool scale_short_pieces = true;
  /// every wall contact carries the wall stiffness of the rod length it stands for: a capsule's
  /// contacts of one wall layer share its K l / (2 r) by the cells of their points along its
  /// axis (each at most l/2 wide, clipped to the capsule's segment), set per contact after
  /// MuJoCo's collision step (docs/reference-engine.md "Contacts by rod length"). false: the
  /// fixed per-contact K/2 of the MJCF (with `scale_short_pieces`), which counts a short wall
  /// piece once per capsule reaching it, end caps included
  bool contacts_by_rod_length = true;
  /// the joints of the chain behind the access point are held straight (bending and twist, by
  /// joint equalities switched on while the joint lies behind it), so the chain is clamped in
  /// position and tangent at the access point as our engine's rod is; false leaves the clamp
  /// to the sheath's contacts alone, which let the chain pivot in the sheath (a cantilever of
  /// the bend's size then bends ~1.6x too far; docs/reference-engine.md). Only with the wall
  /// (`with_wall`): a free chain is clamped by its driver alone
  bool clamp_at_access = true;
  /// with the clamp: a joint that re-enters the sheath (the chain pulled back) is held at the
  /// angle it had when it crossed the access point, and that target is brought linearly to 0
  /// over its first capsule length behind it, as the sheath straightens a real rod gradually
  /// (docs/reference-engine.md "The clamp at the access point"). false snaps it to 0 at once,
  /// which the stiff equality does within ~2 ms: a spike of the proximal and wall forces
  bool ease_reentry = true;
  double sheath_clearance = 0.3e-3;  ///< [m] radial play of the chain in the straight sheath
  /// [N/m per m of chain] the sheath's contact stiffness per capsule is this times l (at least
  /// 10 soft-wall K); our engine's sheath is rigid (it prescribes the rod behind the access
  /// point), so the reference's is as stiff as MuJoCo's 1 ms step allows (docs/reference-engine.md)
  double sheath_stiffness = 1.0e6;
  /// [s] joint armature = k tau^2 (stabilizes light segments; MuJoCo notes)
  double armature_time = 0.03;
  bool elliptic_cone = true;  ///< elliptic friction cone (else pyramidal)
  /// ratio of friction to normal constraint impedance (MuJoCo `impratio`); large makes the soft
  /// friction rows Coulomb-like (see docs)
  double impratio = 200.0;
  /// MuJoCo's constraint solver: Newton (true) or conjugate gradient (false). Both minimize the
  /// same convex problem to the tolerance 1e-10; Newton factorizes an nv x nv Hessian every step
  /// and updates it per elliptic-cone contact (O(contacts nv^2)), which makes it the costliest
  /// stage of a long chain (docs/reference-engine.md "Cost of a step")
  bool newton_solver = false;
  /// MuJoCo's Euler integrator treats joint damping implicitly, with a second factorization of
  /// the chain's dense nv x nv mass matrix every step; false applies the same damping
  /// explicitly (-c qdot, h c / m ~ 0.02 at dt = 1 ms; docs/reference-engine.md)
  bool implicit_damping = false;
  int solver_iterations = 200;  ///< most solver iterations per step
  /// [m/s] when the trajectory starts at a non-zero insertion, the chain is fed there first at
  /// this speed (at least 0.1 s) and held 0.2 s, not recorded: the same as `simulate`
  double feed_speed = 0.02;
  int record_every = 1;  ///< keep every k-th step's report
  /// called every so often with the fraction done in [0, 1]; may be empty
  std::function<void(double)> progress;
};

/// The MJCF text of the reference model for `m` (docs and tests). `max_insertion` [m] sizes the
/// chain when options.chain_length <= 0. Throws std::invalid_argument for a lumen that is not a
/// procedural tube (mesh/CT lumens are out of scope), a missing lumen, or bad options.
std::string build_mjcf(const Model& m, const ReferenceOptions& opt, double max_insertion);

/// One contact between the chain and the vessel wall after a step (sheath contacts excluded).
struct ReferenceContact {
  int segment = -1;              ///< capsule index, proximal first
  Vec3 position = Vec3::Zero();  ///< [m] contact point, world frame
  Vec3 normal = Vec3::UnitX();   ///< unit contact normal, world frame (MuJoCo's frame axis 0)
  double depth = 0.0;            ///< [m] penetration into the soft wall's inner face
  double normal_force = 0.0;     ///< [N] |normal force|
  double friction_force = 0.0;   ///< [N] tangential magnitude
  bool stiff = false;            ///< on the stiff layer beyond max_deformation
};

/// One reference simulation, stepped by hand (tests, benchmarks). Owns its mjModel and mjData.
class ReferenceSim {
 public:
  /// Builds and compiles the MJCF; the chain starts straight with its tip at the access point
  /// advanced by `initial_insertion` [m]. Throws std::invalid_argument / std::runtime_error
  /// (MuJoCo compile errors, with MuJoCo's message).
  ReferenceSim(const Model& m, const ReferenceOptions& opt, double max_insertion,
               double initial_insertion = 0.0);
  ~ReferenceSim();
  ReferenceSim(const ReferenceSim&) = delete;
  ReferenceSim& operator=(const ReferenceSim&) = delete;

  /// Drives the slide to `input.insertion` and the rotation hinge to `input.rotation` and
  /// advances one dt. Returns the step's report (f_blood, f_viscous, f_fused are NaN: MuJoCo
  /// simulates no flow). Throws std::runtime_error when MuJoCo diverges (bad qacc reset).
  StepReport step(const DeviceInput& input);

  /// Constant external force [N] on the tip capsule's centre of mass, world frame (tests).
  void set_tip_force(const Vec3& f_W);

  double time() const noexcept;  ///< [s]
  int n_segments() const noexcept;
  double segment_length() const noexcept;  ///< [m]
  double chain_length() const noexcept;    ///< [m]
  /// [m] centre of every capsule, proximal first
  std::vector<Vec3> capsule_centres() const;
  /// [m] tip (distal end of the last capsule)
  Vec3 tip_position() const;
  const std::string& mjcf() const noexcept;
  /// the wall contacts of the last step (tests, per-element comparisons)
  std::vector<ReferenceContact> contacts() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Runs `traj` from t = 0 to its duration with the model's dt in MuJoCo and returns the
/// reports (the same columns as `simulate`; blood, viscous and fused are NaN, written empty by
/// write_trace_csv). Throws as ReferenceSim.
std::vector<StepReport> run_reference(const Model& m, const Trajectory& traj,
                                      const ReferenceOptions& opt = {});

}  // namespace af
