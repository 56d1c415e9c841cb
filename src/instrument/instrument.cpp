// Instrument material and geometry, validation and the built-in presets. The numbers behind each
// preset and the assumptions where the paper gives none are in docs/physics-materials.md.
#include "angioforce/instrument/instrument.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "angioforce/math.hpp"

namespace af {

double InstrumentParams::area() const noexcept {
  return kPi * (radius * radius - inner_radius * inner_radius);
}

double InstrumentParams::second_moment() const noexcept {
  const double r2 = radius * radius;
  const double ri2 = inner_radius * inner_radius;
  return kPi / 4.0 * (r2 * r2 - ri2 * ri2);
}

double InstrumentParams::polar_moment() const noexcept { return 2.0 * second_moment(); }

double InstrumentParams::shear_modulus() const noexcept {
  return young_modulus / (2.0 * (1.0 + poisson_ratio));
}

namespace {

[[noreturn]] void fail(const std::string& field, double value, const char* unit, const char* rule) {
  std::ostringstream os;
  os.precision(6);
  os << "instrument." << field << " = " << value << (unit[0] ? " " : "") << unit << " " << rule;
  throw std::invalid_argument(os.str());
}

// shared defaults of every preset: the discretization the scenarios usually override
InstrumentParams base(const char* name) {
  InstrumentParams p;
  p.name = name;
  p.length = 0.3;
  p.n_nodes = 200;
  return p;
}

}  // namespace

void validate(const InstrumentParams& p) {
  // each check names the field, its value and the rule
  if (!std::isfinite(p.radius) || p.radius <= 0.0) fail("radius", p.radius, "m", "must be > 0");
  if (!std::isfinite(p.inner_radius) || p.inner_radius < 0.0)
    fail("inner_radius", p.inner_radius, "m", "must be >= 0");
  if (p.inner_radius >= p.radius) {
    std::ostringstream os;
    os << "instrument.inner_radius = " << p.inner_radius
       << " m must be < instrument.radius = " << p.radius << " m";
    throw std::invalid_argument(os.str());
  }
  if (!std::isfinite(p.young_modulus) || p.young_modulus <= 0.0)
    fail("young_modulus", p.young_modulus, "Pa", "must be > 0");
  if (!std::isfinite(p.poisson_ratio) || p.poisson_ratio <= -1.0 || p.poisson_ratio >= 0.5)
    fail("poisson_ratio", p.poisson_ratio, "", "must be in (-1, 0.5)");
  if (!std::isfinite(p.density) || p.density <= 0.0)
    fail("density", p.density, "kg/m^3", "must be > 0");
  if (!std::isfinite(p.length) || p.length <= 0.0) fail("length", p.length, "m", "must be > 0");
  if (p.n_nodes < 3 || p.n_nodes > 100000) fail("n_nodes", p.n_nodes, "", "must be in [3, 100000]");
}

InstrumentParams instrument_preset(const std::string& name) {
  if (name == "paper-catheter") {
    // paper §III.A: r = 0.24 cm (S = 0.0576 pi cm^2). No material given: we assume a solid soft
    // polymer rod (thermoplastic-polyurethane-like), E = 20 MPa, typical value.
    InstrumentParams p = base("paper-catheter");
    p.radius = 2.4e-3;
    p.inner_radius = 0.0;
    p.young_modulus = 20.0e6;
    p.poisson_ratio = 0.45;
    p.density = 1150.0;
    return p;
  }
  if (name == "paper-guidewire") {
    // paper §III.A: r = 0.1 cm. Assumed: a 0.035" nitinol core (E = 75 GPa) in a polyurethane
    // jacket (E = 20 MPa) out to r = 1 mm, homogenized to the same E I and mass per length.
    InstrumentParams p = base("paper-guidewire");
    p.radius = 1.0e-3;
    p.inner_radius = 0.0;
    p.young_modulus = 2.95e9;
    p.poisson_ratio = 0.33;
    p.density = 2200.0;
    return p;
  }
  if (name == "guidewire-035") {
    // 0.035 inch = 0.889 mm diameter solid nitinol, austenite E = 75 GPa, 6450 kg/m^3
    InstrumentParams p = base("guidewire-035");
    p.radius = 0.5 * 0.035 * 0.0254;
    p.inner_radius = 0.0;
    p.young_modulus = 75.0e9;
    p.poisson_ratio = 0.33;
    p.density = 6450.0;
    return p;
  }
  if (name == "catheter-5fr") {
    // 5 Fr = 5/3 mm OD, 1.17 mm ID (takes a 0.038" wire), Pebax 72D-class polyether block amide
    InstrumentParams p = base("catheter-5fr");
    p.radius = 0.5 * 5.0 / 3.0 * 1e-3;
    p.inner_radius = 0.5 * 1.17e-3;
    p.young_modulus = 0.5e9;
    p.poisson_ratio = 0.40;
    p.density = 1010.0;
    return p;
  }
  std::ostringstream os;
  os << "unknown instrument preset '" << name << "'; known:";
  for (const auto& n : instrument_preset_names()) os << " " << n;
  throw std::invalid_argument(os.str());
}

std::vector<std::string> instrument_preset_names() {
  return {"catheter-5fr", "guidewire-035", "paper-catheter", "paper-guidewire"};
}

}  // namespace af
