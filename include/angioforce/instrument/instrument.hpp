#pragma once
/// Instrument (guidewire or catheter) material and geometry, and the built-in presets.

#include <string>
#include <vector>

namespace af {

/// Material and geometry of an elastic instrument (a rod of circular, possibly hollow, section).
struct InstrumentParams {
  std::string name;             ///< preset or user name
  double radius = 1.0e-3;       ///< [m] outer radius r
  double inner_radius = 0.0;    ///< [m] lumen of a catheter tube, 0 for a solid wire
  double young_modulus = 50e9;  ///< [Pa] E of the rod material
  double poisson_ratio = 0.33;  ///< [-] gives G = E / (2 (1 + nu))
  double density = 6450.0;      ///< [kg/m^3]
  double length = 0.3;          ///< [m] simulated length (tip to the proximal driven end)
  int n_nodes = 200;            ///< discretization: nodes along `length` (>= 3)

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
  /// [m] rest spacing of nodes
  double segment_length() const noexcept { return length / (n_nodes - 1); }
};

/// Built-in presets: "paper-catheter" (r = 2.4 mm), "paper-guidewire" (r = 1 mm),
/// "guidewire-035" (0.035" nitinol), "catheter-5fr" (5 Fr polymer tube). Sources and
/// assumptions in docs/physics-materials.md. Throws std::invalid_argument listing the known names
/// when unknown.
InstrumentParams instrument_preset(const std::string& name);
std::vector<std::string> instrument_preset_names();

/// Throws std::invalid_argument naming the field, its value and the rule it breaks
/// ("instrument.radius = -0.001 m must be > 0"): radius > 0, 0 <= inner_radius < radius,
/// young_modulus > 0, poisson_ratio in (-1, 0.5), density > 0, length > 0, n_nodes in
/// [3, 100000]; every value finite.
void validate(const InstrumentParams& p);

}  // namespace af
