#pragma once
/// Coaxial instrument sets: two or three nested instruments (a catheter over a guidewire, a guide
/// catheter, a microcatheter and a wire), each with its own degrees of freedom and its own
/// insertion and rotation, in contact with each other and with the vessel. docs/physics.md §8.
///
/// The free rows of all instruments are solved as one system (docs/physics.md §8). An inner
/// instrument's lumen is composite: inside the covered length of an outer instrument it is that
/// instrument's lumen (its current centerline, moving, with the clearance of the two radii),
/// elsewhere the vessel; each inner contact element couples its nodes to the outer's segment, so
/// the contact is implicit on both rods and conserves momentum.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "angioforce/sim/model.hpp"
#include "angioforce/sim/simulate.hpp"

namespace af {

/// Contact between nested instruments.
struct CoaxialParams {
  /// [-] friction coefficient between devices: a hydrophilic-coated wire in a catheter lumen,
  /// wetted (docs/physics-materials.md "Between devices")
  double mu = 0.05;
  /// [N/m^2] stiffness of the outer lumen's wall per unit length of the inner rod
  double contact_stiffness = 5.0e7;
  /// [m] length over which the outer's lumen hands the inner rod over to the vessel at the outer
  /// tip (the contact stiffness fades linearly to 0 there, so that no node passage steps it)
  double exit_fade = 1.0e-3;
};

/// Everything needed to build a CoaxialModel.
struct CoaxialSpec {
  /// outer first; all share the vessel lumen, the access port and dt (taken from the first)
  std::vector<ModelSpec> instruments;
  CoaxialParams device;
};

/// The spec of a set from one instrument's spec (vessel, access, forces, sim) and the list of
/// instruments, outer first.
CoaxialSpec make_coaxial_spec(const ModelSpec& base, const std::vector<InstrumentParams>& set,
                              const CoaxialParams& device);

/// Throws std::invalid_argument naming the field: 2 or 3 instruments; each a valid ModelSpec
/// sharing the first one's lumen, access and dt; every inner instrument fits in the lumen of the
/// one around it (its outer radius < the outer's inner radius everywhere); mu >= 0,
/// contact_stiffness > 0, exit_fade > 0, all finite.
void validate(const CoaxialSpec& spec);

class CoaxialLumen;

/// Immutable after build (move-only: the inner instruments' lumens point into it).
struct CoaxialModel {
  CoaxialSpec spec;
  std::vector<Model> models;  ///< one per instrument, outer first
  /// [k]: the composite lumen of instrument k (null for the outermost, whose lumen is the vessel)
  std::vector<std::shared_ptr<CoaxialLumen>> lumens;
  std::vector<std::vector<double>> inner_radius;     ///< [m] lumen radius at node i of instrument k
  std::vector<std::vector<double>> mass_per_length;  ///< [kg/m] at node i of instrument k
  std::vector<std::vector<double>> axial_stiffness;  ///< [N] EA at node i of instrument k

  CoaxialModel() = default;
  CoaxialModel(CoaxialModel&&) = default;
  CoaxialModel& operator=(CoaxialModel&&) = default;
  CoaxialModel(const CoaxialModel&) = delete;
  CoaxialModel& operator=(const CoaxialModel&) = delete;
  int size() const noexcept { return static_cast<int>(models.size()); }
};

/// Validates (`validate(CoaxialSpec)`) and builds every instrument's Model.
CoaxialModel build_coaxial_model(CoaxialSpec spec);

/// Where an inner rod's contact element met the lumen of an outer one this step (internal to the
/// coaxial step; kept in the state so that two states of one model never share it).
struct CoaxialContactRecord {
  int outer = -1;     ///< instrument index of the outer, -1: the element met the vessel
  int seg = 0;        ///< segment (nodes seg, seg+1) of the outer's centerline
  double t = 0.0;     ///< [-] place on that segment
  double fade = 0.0;  ///< [-] stiffness factor at the outer's tip hand-over
  Vec3 wall_velocity = Vec3::Zero();  ///< [m/s]
};

/// What instrument k feels from the devices around it, and gives to the one around it.
struct DeviceContactReport {
  double f_normal = 0.0;    ///< [N] sum of the normal forces from the outer's lumen wall
  double f_friction = 0.0;  ///< [N] sum of the friction forces from the outer's lumen wall
  int contacts = 0;         ///< contact elements touching the outer's lumen wall
  double f_reaction = 0.0;  ///< [N] magnitude of the (relaxed) reaction applied to it by inner ones
};

/// Dynamic state of a set: one State per instrument (their reports are the per-instrument
/// reports) plus the coupling.
struct CoaxialState {
  std::vector<State> s;  ///< state/output per instrument, outer first
  /// [N] input: user-applied force per node of instrument k (after a step, s[k].f_applied is this
  /// plus the force the inner instruments' contact applied to it in that step)
  std::vector<std::vector<Vec3>> f_user;
  std::vector<std::vector<CoaxialContactRecord>> records;  ///< state: per element of k
  std::vector<std::vector<std::int32_t>> vessel_hints;     ///< state: per element of k
  std::vector<DeviceContactReport> device;                 ///< output: per instrument
};

/// One contact element of an inner rod against an outer one's lumen, linearized for the joint
/// solve of the set (internal to the coaxial step).
struct CoaxialCoupling {
  int inner = 0, outer = 0;   ///< instrument indices
  int na = 0;                 ///< inner nodes: 1 (a node) or 2 (an edge's midpoint)
  int ia[2] = {0, 0};         ///< inner nodes
  double sa[2] = {0.0, 0.0};  ///< [-] their weights
  int jb[2] = {0, 0};         ///< outer nodes (a segment)
  double pb[2] = {0.0, 0.0};  ///< [-] their weights
  Mat3 b0 = Mat3::Zero();     ///< [N/m] (K + D/dt) n n^T + c_f0/dt (I - n n^T), as assembled
  double cf0 = 0.0;           ///< [N s/m] friction coefficient at the start-of-step sliding speed
  double cf = 0.0;            ///< [N s/m] at the joint solve's sliding speed
  double mu = 0.0;            ///< [-] friction coefficient between the devices
  double spin2 = 0.0;         ///< [m^2/s^2] (r omega)^2 of the inner's surface spin
  Vec3 f0 = Vec3::Zero();     ///< [N] start-of-step spring force on the inner rod
  Vec3 n = Vec3::Zero();      ///< [-] wall normal (toward the outer's axis)
  double k_dt = 0.0;          ///< [N s/m] K dt
  bool joint = true;          ///< false: outside the joint band, applied explicitly
  /// false: a candidate (inside the outer's lumen, clear of its wall at the start of the step),
  /// not in the rod's own matrix; the joint solve switches it on when it would end in the wall
  bool own = true;
  bool active = true;  ///< false: a candidate not switched on
  double gap0 = 0.0;   ///< [m] a candidate's deformation at the start of the step (<= 0)
  /// [N/m] the element's block with the current friction coefficient
  Mat3 block(double dt) const noexcept {
    return b0 + ((cf - cf0) / dt) * (Mat3::Identity() - n * n.transpose());
  }
};

/// Scratch memory of a set, allocated once.
struct CoaxialWorkspace {
  std::vector<Workspace> w;
  std::vector<double> insertion;  ///< [m] accepted insertion of instrument k this step
  std::vector<Vec3> q_pts;        ///< vessel queries of the outside points, packed
  std::vector<LumenSample> q_out;
  std::vector<std::int32_t> q_hint;
  std::vector<std::int32_t> q_index;
  // the joint solve: every free node of the set in order of path length from the access point,
  // one symmetric profile (skyline) matrix over their positions (docs/physics.md §8)
  std::vector<std::vector<std::int32_t>> global;  ///< [k][i]: joint index of node i of k, or -1
  std::vector<std::int32_t> g_inst, g_node;       ///< instrument and node of joint index g
  std::vector<std::int32_t> g_first;              ///< first joint node coupled to g
  std::vector<std::int64_t> row_off;              ///< start of scalar row r in `sky`
  std::vector<double> sky;                        ///< rows of the lower triangle's profile
  std::vector<double> rhs;                        ///< [N] right-hand side, then dx [m]
  std::int64_t sky_used = 0;                      ///< entries of `sky` in use this step
  std::vector<CoaxialCoupling> couplings;
  int n_couplings = 0;
};
CoaxialState make_coaxial_state(const CoaxialModel& m);
CoaxialWorkspace make_coaxial_workspace(const CoaxialModel& m);

/// Advances every instrument of the set by one dt; inputs[k] drives instrument k (outer first,
/// inputs.size() == m.size()). noexcept and allocation-free.
void step(const CoaxialModel& m, CoaxialState& s, CoaxialWorkspace& w,
          std::span<const DeviceInput> inputs) noexcept;

/// Moves every instrument from its current input to `target` quasi-statically over `duration`
/// seconds of steps (linear in time). Not for real time.
void feed_to(const CoaxialModel& m, CoaxialState& s, CoaxialWorkspace& w,
             std::span<const DeviceInput> target, double duration);

/// Largest number of instruments in a set.
inline constexpr int kMaxSetInstruments = 3;

/// One step of a set: each instrument's own report (its f_proximal, torque_proximal and
/// component forces; the components include its contact with the device around it) and what it
/// feels from the devices around it.
struct CoaxialStepReport {
  int n = 0;  ///< instruments in the set
  std::array<StepReport, kMaxSetInstruments> instrument{};
  std::array<DeviceContactReport, kMaxSetInstruments> device{};
};

/// The reports of the last step of `s`.
CoaxialStepReport report_of(const CoaxialState& s) noexcept;

/// Runs one trajectory per instrument (outer first, same length as the set) from t = 0 to the
/// longest duration, as `simulate` does for one instrument (first fed to the trajectories'
/// start, not recorded). Throws std::invalid_argument for a wrong count or too many steps.
std::vector<CoaxialStepReport> simulate(const CoaxialModel& m,
                                        const std::vector<Trajectory>& trajectories,
                                        const SimulateOptions& opt = {});

/// The composite lumen of an inner instrument (see the file comment). Not for the haptic path of
/// anything but its own set's step, which binds it to the state being stepped; one set is
/// stepped by one thread at a time.
class CoaxialLumen final : public Lumen {
 public:
  CoaxialLumen(std::shared_ptr<const Lumen> vessel, int self)
      : vessel_(std::move(vessel)), self_(self) {}
  void query_batch(std::span<const Vec3> points, std::span<LumenSample> out,
                   std::span<std::int32_t> hints) const noexcept override;
  const CenterlineTree& centerline() const noexcept override { return vessel_->centerline(); }
  void bounds(Vec3& lo, Vec3& hi) const noexcept override { vessel_->bounds(lo, hi); }
  void display_surface(std::vector<float>& xyz,
                       std::vector<std::uint32_t>& triangles) const override {
    vessel_->display_surface(xyz, triangles);
  }
  /// Binds the lumen to the set being stepped; `q_self` [m] is this instrument's insertion.
  void bind(const CoaxialModel* m, CoaxialState* s, CoaxialWorkspace* w,
            double q_self) const noexcept {
    m_ = m;
    s_ = s;
    w_ = w;
    q_self_ = q_self;
  }

 private:
  std::shared_ptr<const Lumen> vessel_;
  int self_ = 0;
  mutable const CoaxialModel* m_ = nullptr;
  mutable CoaxialState* s_ = nullptr;
  mutable CoaxialWorkspace* w_ = nullptr;
  mutable double q_self_ = 0.0;
};

}  // namespace af
