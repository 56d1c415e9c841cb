#pragma once
/// Instrument (guidewire or catheter) material and geometry, and the built-in presets.

#include <string>
#include <vector>

namespace af {

/// Rest (unloaded) shape of one section. Curvature lies in the plane of the material frame's
/// first director: a positive curvature bends the rod toward d1 (docs/physics.md §1).
enum class RestShape {
  kStraight,  ///< no rest curvature
  kAngled,    ///< `angle` spread evenly over `bend_length` centred `angle_distance` from the tip
  kJ,         ///< circular arc of `j_radius` over `angle`, starting at the section's distal end
  kProfile,   ///< piecewise-linear curvature `profile` along arc length
};

/// One sample of a curvature profile.
struct CurvaturePoint {
  double s = 0.0;      ///< [m] arc length from the section's distal end
  double kappa = 0.0;  ///< [1/m] signed rest curvature (> 0 bends toward d1)
};

/// One section of an instrument, counted from the tip (section 0 is the distal one).
struct Section {
  double length = 0.03;         ///< [m] along the rod
  double radius = 1.0e-3;       ///< [m] outer radius r
  double inner_radius = 0.0;    ///< [m] lumen of a tube, 0 for a solid wire
  double young_modulus = 50e9;  ///< [Pa] E
  double density = 6450.0;      ///< [kg/m^3]
  RestShape shape = RestShape::kStraight;
  double angle = 0.0;                   ///< [rad] kAngled: tip angle; kJ: arc angle
  double angle_distance = 0.0;          ///< [m] kAngled: distance of the bend's centre from the tip
  double bend_length = 3.0e-3;          ///< [m] kAngled: length over which the angle is spread
  double j_radius = 3.0e-3;             ///< [m] kJ: radius of the J
  std::vector<CurvaturePoint> profile;  ///< kProfile: s strictly increasing, from 0
  /// [m] length over which stiffness, mass and radius blend linearly into the next (proximal)
  /// section, centred on the joint
  double transition = 0.0;
};

/// Material properties of the rod at one place, after blending sections.
struct RodPoint {
  double radius = 0.0;      ///< [m]
  double area = 0.0;        ///< [m^2] A
  double ei = 0.0;          ///< [N m^2] bending stiffness E I
  double ea = 0.0;          ///< [N] axial stiffness E A
  double gj = 0.0;          ///< [N m^2] torsional stiffness G J
  double rho_a = 0.0;       ///< [kg/m] mass per length
  double rho_j = 0.0;       ///< [kg m] polar inertia per length rho J
  double rest_kappa = 0.0;  ///< [1/m] rest curvature toward d1
};

/// Material and geometry of an elastic instrument (a rod of circular, possibly hollow, section).
/// Either uniform (the fields below, `sections` empty) or a list of sections from the tip, the
/// last one extending to the proximal end. Nodes are spaced evenly, or graded: at most
/// `fine_spacing` over the distal `fine_length`, growing geometrically toward the hand.
struct InstrumentParams {
  std::string name;             ///< preset or user name
  double radius = 1.0e-3;       ///< [m] outer radius r
  double inner_radius = 0.0;    ///< [m] lumen of a catheter tube, 0 for a solid wire
  double young_modulus = 50e9;  ///< [Pa] E of the rod material
  double poisson_ratio = 0.33;  ///< [-] gives G = E / (2 (1 + nu))
  double density = 6450.0;      ///< [kg/m^3]
  double length = 0.3;          ///< [m] simulated length (tip to the proximal driven end)
  int n_nodes = 200;            ///< discretization: nodes along `length` (>= 3)
  /// sections from the tip; empty: one uniform straight section with the fields above. When
  /// given, the uniform fields describe the distal section (radius, E and density of section 0)
  std::vector<Section> sections;
  double fine_spacing = 0.0;  ///< [m] graded nodes: spacing over the distal part; 0: uniform
  double fine_length = 0.05;  ///< [m] graded nodes: length of the finely spaced distal part

  /// [m^2] cross-section area pi (r^2 - r_i^2)
  double area() const noexcept;
  /// [m^4] second moment of area pi/4 (r^4 - r_i^4)
  double second_moment() const noexcept;
  /// [m^4] polar moment of area, 2 I
  double polar_moment() const noexcept;
  /// [Pa] shear modulus
  double shear_modulus() const noexcept;
  /// [N m^2] bending stiffness E I
  double bending_stiffness() const noexcept { return young_modulus * second_moment(); }
  /// [N m^2] torsional stiffness G J
  double torsional_stiffness() const noexcept { return shear_modulus() * polar_moment(); }
  /// [m] rest spacing of nodes when uniform
  double segment_length() const noexcept { return length / (n_nodes - 1); }
  /// Properties at arc length `s` [m] from the tip, sections blended across their transitions.
  RodPoint at(double s) const noexcept;
  /// Rest curvature alone at arc length `s` [m] from the tip [1/m] (cheaper than at()).
  double rest_kappa(double s) const noexcept;
  /// Rest turning angle: the rest curvature integrated over [a, b] (a <= b, arc lengths from
  /// the tip) by the midpoint rule on `samples` points [rad].
  double rest_turn(double a, double b, int samples) const noexcept;
  /// Rest node positions as arc length from the tip, node 0 proximal (u[0] = length) to the tip
  /// (u[n-1] = 0): uniform, or graded when fine_spacing > 0.
  std::vector<double> node_arc_lengths() const;
};

/// Built-in presets: "paper-catheter" (r = 2.4 mm), "paper-guidewire" (r = 1 mm),
/// "guidewire-035" (0.035" nitinol), "catheter-5fr" (5 Fr polymer tube) and the sectioned,
/// shaped real devices listed by instrument_preset_names(). Sources and assumptions in
/// docs/physics-materials.md. Throws std::invalid_argument listing the known names
/// when unknown.
InstrumentParams instrument_preset(const std::string& name);
std::vector<std::string> instrument_preset_names();

/// Throws std::invalid_argument naming the field, its value and the rule it breaks
/// ("instrument.radius = -0.001 m must be > 0"): radius > 0, 0 <= inner_radius < radius,
/// young_modulus > 0, poisson_ratio in (-1, 0.5), density > 0, length > 0, n_nodes in
/// [3, 100000]; every value finite; every section likewise (length > 0, shape parameters in
/// range, profile s increasing), the sections before the last (which runs to the proximal end)
/// shorter than `length` together; fine_spacing >= 0, fine_length > 0.
void validate(const InstrumentParams& p);

/// Name of a rest shape as the scenario format writes it ("straight", "angled", "j", "profile").
const char* rest_shape_name(RestShape s) noexcept;

}  // namespace af
