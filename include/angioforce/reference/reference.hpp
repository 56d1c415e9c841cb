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
  double sheath_clearance = 0.3e-3;  ///< [m] radial play of the chain in the straight sheath
  /// [s] joint armature = k tau^2 (stabilizes light segments; MuJoCo notes)
  double armature_time = 0.03;
  bool elliptic_cone = true;  ///< elliptic friction cone (else pyramidal)
  /// ratio of friction to normal constraint impedance (MuJoCo `impratio`); large makes the soft
  /// friction rows Coulomb-like (see docs)
  double impratio = 200.0;
  int solver_iterations = 50;  ///< Newton iterations per step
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
