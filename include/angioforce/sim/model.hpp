#pragma once
/// The engine's static model, dynamic state and scratch workspace (MuJoCo/Drake split), and the
/// step function that advances them. docs/architecture.md §2.

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "angioforce/forces/forces.hpp"
#include "angioforce/fusion/fusion.hpp"
#include "angioforce/instrument/instrument.hpp"
#include "angioforce/motion.hpp"
#include "angioforce/vessel/lumen.hpp"

namespace af {

/// Everything needed to build a Model; filled by the scenario loader or by code.
struct ModelSpec {
  std::string name = "unnamed";
  std::shared_ptr<const Lumen> lumen;  ///< shared: immutable and may back several models
  AccessPort access;
  InstrumentParams instrument;
  ForceParams forces;
  FusionWeights fusion;
  double dt = 1.0e-3;    ///< [s] time step
  double gravity = 0.0;  ///< [m/s^2] along -z; 0 by default (buoyancy ~ weight)
  /// [1/s] mass-proportional damping of the rod (blood and tissue damping not in the models)
  double mass_damping = 20.0;
  /// [s] stiffness-proportional (Rayleigh) damping of bending and torsion
  double stiffness_damping = 1.0e-4;
  /// blood flow and viscous forces are applied to the rod dynamics (not only reported)
  bool apply_flow_forces = true;
};

/// An interval of a ModelSpec field. Each range below is the one definition used by
/// `validate(ModelSpec)`, by the scenario reader (key by key, naming file and key) and stated by
/// docs/scenario.schema.json (tests/io/scenario_test.cpp checks that the schema agrees).
struct FieldRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;  ///< lo itself is outside
  bool hi_open = false;  ///< hi itself is outside
  /// True when v lies in the interval (never for NaN).
  constexpr bool holds(double v) const noexcept {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
};

/// [s] sim.dt_s: from 50x below the fastest haptic rate (20 kHz) to 10 ms, the largest step the
/// rod solver is validated for (docs/physics.md).
inline constexpr FieldRange kDtRange{1e-6, 0.01};
/// [m/s] forces.friction.stick_velocity_m_s: the friction law divides by it, so > 0.
inline constexpr FieldRange kStickVelocityRange{0.0, std::numeric_limits<double>::infinity(), true};

/// Throws std::invalid_argument naming the field and value when `spec` is not a valid model
/// specification: the checks `build_model` makes, without building.
void validate(const ModelSpec& spec);

/// Immutable, validated model. Build with `build_model`.
///
/// Node i sits at rest arc length u[i] from the tip (node 0 proximal, n-1 the tip); edge e joins
/// nodes e and e+1. The scalar fields are those of the distal section (for a uniform instrument,
/// of the whole rod); the per-node and per-edge arrays carry the sections and the grading.
struct Model {
  ModelSpec spec;
  // derived, all SI
  int n_nodes = 0;
  double h = 0.0;                  ///< [m] smallest rest node spacing (uniform: the spacing)
  double node_mass = 0.0;          ///< [kg] mass of the tip node
  double node_inertia = 0.0;       ///< [kg m^2] polar inertia of the tip edge about its axis
  double stretch_stiffness = 0.0;  ///< [N/m] EA/h of the tip edge
  double bend_stiffness = 0.0;     ///< [N m^2] EI at the tip
  double twist_stiffness = 0.0;    ///< [N m^2] GJ at the tip
  double contact_area = 0.0;       ///< [m^2] S = pi r^2 at the tip (paper eq. 2)
  bool shaped = false;             ///< some rest curvature is not zero

  std::vector<double> u;             ///< [m] rest arc length of node i from the tip
  std::vector<double> edge_len;      ///< [m] rest length of edge e
  std::vector<double> mass;          ///< [kg] node mass
  std::vector<double> radius;        ///< [m] outer radius at node i
  std::vector<double> area;          ///< [m^2] contact area S = pi r^2 at node i
  std::vector<double> ei;            ///< [N m^2] bending stiffness at node i
  std::vector<double> rest_turn;     ///< [rad] rest turning angle at node i (toward d1)
  std::vector<double> edge_ea;       ///< [N/m] stretching stiffness EA / l of edge e
  std::vector<double> inv_edge_len;  ///< [1/m] 1 / edge_len, for the step's curvature stencils
  std::vector<double> joint_weight;  ///< [N m] EI / cell length of interior node i (bending)
  std::vector<double> edge_inertia;  ///< [kg m^2] polar inertia of edge e
  std::vector<double> node_gj;       ///< [N m] torsional stiffness GJ / l_i between edges i-1, i
};

/// Validates `spec` (`validate(ModelSpec)`: throws std::invalid_argument naming the field and
/// value) and derives.
Model build_model(ModelSpec spec);

/// Bit flags of StepReport::events.
enum StepEvent : std::uint32_t {
  kEventExcessiveDeformation = 1u << 0,  ///< some element exceeded max_deformation
  kEventNonFinite = 1u << 1,             ///< the state went non-finite; forces zeroed, state reset
  kEventInputRejected = 1u << 2,         ///< input not finite or out of range; previous kept
};

/// What one step reports (docs/architecture.md §3). Forces [N], torque [N m], lengths [m].
struct StepReport {
  double t = 0.0;
  double insertion = 0.0;
  double rotation = 0.0;
  Vec3 p_tip = Vec3::Zero();
  double f_collision = 0.0;
  double f_friction = 0.0;
  double f_blood = 0.0;
  double f_viscous = 0.0;
  double f_sum = 0.0;
  double f_fused = 0.0;
  double f_proximal = 0.0;       ///< axial reaction at the driven end, > 0 resists insertion
  double torque_proximal = 0.0;  ///< reaction torque at the driven end, > 0 resists rotation
  int contacts = 0;              ///< contact elements (nodes) touching the wall
  double max_deformation = 0.0;  ///< [m] largest wall deformation dX this step
  std::uint32_t events = 0;      ///< StepEvent bits
  /// [N] what f_proximal is made of (docs/physics.md "What the hand feels"): the axial share
  /// of each component's force on the rod (collision, friction, blood, viscous; > 0 resists
  /// insertion), as the implicit step applied it; f_proximal minus their sum is the rest
  /// (inertia, mass damping, gravity, applied forces). Computed in the momentum balance that
  /// gives f_proximal (src/sim/step.cpp, integrate_positions)
  std::array<double, kNumComponents> proximal_parts{};
  /// [N] of proximal_parts, the share that vanishes at rest: contact damping, friction, the drag
  /// of the rod's own velocity
  std::array<double, kNumComponents> proximal_motion_parts{};
  // appended fields (the ones above keep their order for the C ABI and the trace)
  /// [rad] rotation of the tip's material frame about its tangent since the start
  double tip_rotation = 0.0;
  /// index of the centerline branch the tip is in (Lumen::centerline().branches), -1 in the
  /// sheath
  int tip_branch = -1;
  std::array<double, kNumComponents> components() const noexcept {
    return {f_collision, f_friction, f_blood, f_viscous};
  }
};

/// Per-node contact result of the last step (for views and tests).
struct NodeContact {
  double deformation = 0.0;     ///< [m] dX, 0 when not in contact
  double normal_force = 0.0;    ///< [N] F_c of the element
  double friction_force = 0.0;  ///< [N] |F_f| of the element
  Vec3 n_wall = Vec3::UnitX();
};

/// Dynamic state: everything that changes per step. Sized by `make_state`.
///
/// state: what `step` reads and advances; a copy of these restores a run exactly.
/// input: set by the caller, read by `step`.
/// output: written by every step for the caller; `step` never reads it back.
struct State {
  // time: derived from the step count, t = t_origin + (n_steps - n_origin) dt, so that no
  // caller has to overwrite it to avoid the drift of summing dt; `set_time` moves the origin
  double t = 0.0;                  ///< [s] output: time after the last step
  double t_origin = 0.0;           ///< [s] state: the time at step count n_origin
  std::uint64_t n_origin = 0;      ///< state: the step count at t_origin
  std::uint64_t n_steps = 0;       ///< state: steps taken since make_state
  DeviceInput input;               ///< state: last accepted input
  std::vector<Vec3> x;             ///< [m] state: node positions, 0 = proximal end, n-1 = tip
  std::vector<Vec3> v;             ///< [m/s] state: node velocities
  std::vector<double> twist;       ///< [rad] state: edge rotation angle about its axis (n-1)
  std::vector<double> twist_rate;  ///< [rad/s] state
  /// state: reference director a_e of each edge, orthogonal to its tangent, moved by
  /// time-parallel transport; the material frame is a_e turned by twist[e] about the tangent
  std::vector<Vec3> ref_dir;
  std::vector<std::int32_t> hints;      ///< state: lumen query hints per node (warm starts)
  std::vector<std::int32_t> hints_mid;  ///< state: lumen query hints per edge midpoint
  /// [N] input: user-applied external force per node (tests, magnetic steering); zero by default
  std::vector<Vec3> f_applied;
  std::vector<NodeContact> contact;  ///< output: last step's per-node contact
  StepReport report;                 ///< output: last step's report
  std::uint64_t n_faults = 0;        ///< output: steps that hit kEventNonFinite
};

/// Sets the time of `s` to `t` [s]: after k more steps it is t + k dt (from the step count).
inline void set_time(State& s, double t) noexcept {
  s.t = t;
  s.t_origin = t;
  s.n_origin = s.n_steps;
}

/// Scratch memory for `step`, allocated once.
struct Workspace {
  std::vector<LumenSample> samples;       ///< lumen answers for the free nodes
  std::vector<double> band;               ///< block-banded system matrix (3x3 blocks per node)
  std::vector<double> rhs;                ///< [N] right-hand side, then the solution dx [m]
  std::vector<double> dx;                 ///< [m] position increments of all nodes
  std::vector<Vec3> f;                    ///< [N] explicit forces per node at the start of the step
  std::vector<double> tdiag, tsub, trhs;  ///< torsion tridiagonal system
  std::vector<double> dphi;               ///< [rad] twist increments of all edges
  std::vector<double> immersed;           ///< [m] immersed length of each node's cell
  std::vector<Vec3> contact_n;            ///< per-node contact normal of this step
  std::vector<double> contact_k;          ///< [N/m] per-node implicit contact stiffness
  std::vector<double> contact_d;          ///< [N s/m] per-node contact damping D
  std::vector<double> contact_f0;         ///< [N] spring part of F_c at the start of the step
  std::vector<double> friction_c;         ///< [N s/m] per-node regularized friction coefficient
  std::vector<double> viscous_c;          ///< [N s/m] per-node Stokes coefficient k eta l
  std::vector<Vec3> blood_v;              ///< [m/s] mean blood velocity at each node
  std::vector<double> blood_f;            ///< [N] |F_b| of each node
  std::vector<Vec3> blood_dir;            ///< unit flow direction at each node
  std::vector<Vec3> tangent;              ///< unit edge tangents at the start of the step, then
                                          ///< at its end (from transport_frames)
  std::vector<double> edge_l;             ///< [m] edge lengths at the start of the step
  std::vector<double> ref_twist;          ///< [rad] reference twist at node i (edges i-1, i)
  std::vector<Vec3> rest_c;               ///< rest curvature vector of node i (world frame)
  std::vector<double> bend_w;             ///< [N m] bending weight EI / l of node i
  // contact elements at the edge midpoints (docs/physics.md §3: Simpson's rule along each edge)
  std::vector<LumenSample> samples_mid;  ///< lumen answers for the midpoints
  std::vector<Vec3> mid_n;               ///< contact normal per midpoint
  std::vector<double> mid_k;             ///< [N/m] implicit contact stiffness per midpoint
  std::vector<double> mid_d;             ///< [N s/m] contact damping per midpoint
  std::vector<double> mid_f0;            ///< [N] spring part of F_c at the start of the step
  std::vector<double> mid_cf;            ///< [N s/m] regularized friction coefficient
  std::vector<std::int32_t> mid_list;    ///< edges whose midpoint is near the wall this step
  std::vector<Vec3> mid_q;               ///< [m] their midpoints, packed for one query
  std::vector<LumenSample> mid_s;        ///< their lumen answers, packed
  std::vector<std::int32_t> mid_h;       ///< their hints, packed
};

/// Soft-wall stiffness of one contact node whose cell has length `cell_length` [m] against a
/// wall of thickness `wall_thickness` [m]: the paper's K = E S / X (eq. 2) scaled by
/// cell_length / (2 r), one paper element being the rod length 2r whose footprint is S = pi r^2
/// (docs/physics.md §3) [N/m]. The reference engine uses the same mapping.
double calc_node_wall_stiffness(const Model& m, double wall_thickness, double cell_length) noexcept;

/// Creates the initial state: tip at the access point (insertion 0), rod straight in the sheath.
State make_state(const Model& m);
Workspace make_workspace(const Model& m);

/// Advances one step of dt with `input`. noexcept and allocation-free; on a non-finite state it
/// zeroes every force in the report, sets kEventNonFinite, counts it and resets the rod to the
/// straight sheath configuration at the current insertion.
void step(const Model& m, State& s, Workspace& w, const DeviceInput& input) noexcept;

/// Moves the instrument from its current insertion to `input` quasi-statically over `duration`
/// seconds of steps (used to start a trajectory that does not begin at 0). Not for real time.
void feed_to(const Model& m, State& s, Workspace& w, const DeviceInput& input, double duration);

}  // namespace af
