// Instrument material and geometry, validation and the built-in presets. The numbers behind each
// preset and the assumptions where the paper gives none are in docs/physics-materials.md.
#include "angioforce/instrument/instrument.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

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

// the uniform fields as one straight section
Section uniform_section(const InstrumentParams& p) {
  Section s;
  s.length = p.length;
  s.radius = p.radius;
  s.inner_radius = p.inner_radius;
  s.young_modulus = p.young_modulus;
  s.density = p.density;
  return s;
}

// stiffness, mass and radius of a section (no rest curvature)
RodPoint section_point(const Section& c, double poisson) noexcept {
  const double r2 = c.radius * c.radius;
  const double ri2 = c.inner_radius * c.inner_radius;
  const double i2 = kPi / 4.0 * (r2 * r2 - ri2 * ri2);
  RodPoint q;
  q.radius = c.radius;
  q.area = kPi * (r2 - ri2);
  q.ei = c.young_modulus * i2;
  q.ea = c.young_modulus * q.area;
  q.gj = c.young_modulus / (2.0 * (1.0 + poisson)) * 2.0 * i2;
  q.rho_a = c.density * q.area;
  q.rho_j = c.density * 2.0 * i2;
  return q;
}

// rest curvature of section `c` at arc length `sl` from its distal end [1/m]
double section_kappa(const Section& c, double sl) noexcept {
  switch (c.shape) {
    case RestShape::kStraight:
      return 0.0;
    case RestShape::kAngled: {
      const double half = 0.5 * c.bend_length;
      return std::abs(sl - c.angle_distance) <= half ? c.angle / c.bend_length : 0.0;
    }
    case RestShape::kJ:
      return sl <= c.j_radius * c.angle ? 1.0 / c.j_radius : 0.0;
    case RestShape::kProfile: {
      const auto& pr = c.profile;
      if (pr.empty() || sl > pr.back().s) return pr.empty() ? 0.0 : pr.back().kappa;
      for (std::size_t j = 1; j < pr.size(); ++j) {
        if (sl <= pr[j].s) {
          const double a = (sl - pr[j - 1].s) / (pr[j].s - pr[j - 1].s);
          return pr[j - 1].kappa + a * (pr[j].kappa - pr[j - 1].kappa);
        }
      }
      return pr.front().kappa;
    }
  }
  return 0.0;
}

RodPoint blend(const RodPoint& a, const RodPoint& b, double w) noexcept {
  // linear blend of every property, w = 0 gives a
  auto mix = [w](double x, double y) { return x + w * (y - x); };
  RodPoint q;
  q.radius = mix(a.radius, b.radius);
  q.area = mix(a.area, b.area);
  q.ei = mix(a.ei, b.ei);
  q.ea = mix(a.ea, b.ea);
  q.gj = mix(a.gj, b.gj);
  q.rho_a = mix(a.rho_a, b.rho_a);
  q.rho_j = mix(a.rho_j, b.rho_j);
  return q;
}

}  // namespace

RodPoint InstrumentParams::at(double s) const noexcept {
  if (sections.empty()) return section_point(uniform_section(*this), poisson_ratio);
  // find the section holding s; the last one runs to the proximal end
  const std::size_t ns = sections.size();
  std::size_t j = 0;
  double start = 0.0;
  while (j + 1 < ns && s > start + sections[j].length) {
    start += sections[j].length;
    ++j;
  }
  const Section& c = sections[j];
  RodPoint q = section_point(c, poisson_ratio);
  // blend across the joint with the next section (distal half of the transition lies in c)
  const double end = start + c.length;
  if (j + 1 < ns && c.transition > 0.0 && s > end - 0.5 * c.transition) {
    const double w = (s - (end - 0.5 * c.transition)) / c.transition;
    q = blend(q, section_point(sections[j + 1], poisson_ratio), std::clamp(w, 0.0, 0.5));
  }
  // and with the previous one (its transition's proximal half lies in c)
  if (j > 0 && sections[j - 1].transition > 0.0 && s < start + 0.5 * sections[j - 1].transition) {
    const double tr = sections[j - 1].transition;
    const double w = (s - (start - 0.5 * tr)) / tr;
    q = blend(section_point(sections[j - 1], poisson_ratio), q, std::clamp(w, 0.5, 1.0));
  }
  q.rest_kappa = section_kappa(c, s - start);
  return q;
}

double InstrumentParams::rest_kappa(double s) const noexcept {
  double start = 0.0;
  for (std::size_t j = 0; j < sections.size(); ++j) {
    const Section& c = sections[j];
    if (s <= start + c.length || j + 1 == sections.size()) return section_kappa(c, s - start);
    start += c.length;
  }
  return 0.0;
}

double InstrumentParams::rest_turn(double a, double b, int samples) const noexcept {
  if (sections.empty() || !(b > a) || samples < 1) return 0.0;
  double t = 0.0;
  for (int j = 0; j < samples; ++j) t += rest_kappa(a + (j + 0.5) * (b - a) / samples);
  return t * (b - a) / samples;
}

std::vector<double> InstrumentParams::node_arc_lengths() const {
  const int ne = n_nodes - 1;
  std::vector<double> u(static_cast<std::size_t>(n_nodes), 0.0);
  const double h = length / ne;
  if (!(fine_spacing > 0.0) || h <= fine_spacing || fine_length >= length) {
    for (int i = 0; i < n_nodes; ++i) u[static_cast<std::size_t>(i)] = (ne - i) * h;
    return u;
  }
  // fine edges over the distal fine_length, then edges growing by a factor g toward the hand
  const int nf = static_cast<int>(std::ceil(fine_length / fine_spacing - 1e-9));
  const int nr = ne - nf;
  if (nr < 1) {
    std::ostringstream os;
    os << "instrument.n_nodes = " << n_nodes << " is too few for fine_spacing_m = " << fine_spacing
       << " over fine_length_m = " << fine_length << " (needs more than " << nf + 1 << ")";
    throw std::invalid_argument(os.str());
  }
  const double h0 = fine_length / nf;
  const double rest = length - fine_length;
  auto sum = [&](double g) {
    // h0 (g + g^2 + ... + g^nr)
    double t = 0.0, p = 1.0;
    for (int j = 0; j < nr; ++j) {
      p *= g;
      t += p;
    }
    return h0 * t;
  };
  double g = 1.0;
  if (sum(1.0) < rest) {
    double lo = 1.0, hi = 2.0;
    while (sum(hi) < rest) hi *= 2.0;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (sum(mid) < rest ? lo : hi) = mid;
    }
    g = 0.5 * (lo + hi);
  }
  // node n-1 is the tip; walk toward the hand
  double s = 0.0;
  double step = h0;
  for (int e = 0; e < ne; ++e) {
    const int i = ne - e;  // node at the distal end of this edge
    u[static_cast<std::size_t>(i)] = s;
    if (e >= nf) step *= g;
    s += (e < nf) ? h0 : (g > 1.0 ? step : rest / nr);
  }
  u[0] = length;  // exact, no round-off in the last edge
  return u;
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

constexpr double kInch = 0.0254;          // [m]
constexpr double kDeg = kPi / 180.0;      // [rad]
constexpr double kFrench = 1.0e-3 / 3.0;  // [m] of outer diameter per French

// homogenized E of a round wire of outer radius r whose bending stiffness is `ei` [Pa]
double e_for(double ei, double r) { return ei / (kPi / 4.0 * r * r * r * r); }

Section sec(double length, double r, double ri, double e, double rho, double transition) {
  Section c;
  c.length = length;
  c.radius = r;
  c.inner_radius = ri;
  c.young_modulus = e;
  c.density = rho;
  c.transition = transition;
  return c;
}

// a real device: sections from the tip, the proximal one running to the hand; graded nodes
InstrumentParams device(const char* name, double length, std::vector<Section> secs) {
  InstrumentParams p = base(name);
  p.length = length;
  p.n_nodes = 200;
  p.fine_spacing = 1.0e-3;
  p.fine_length = 0.05;
  p.sections = std::move(secs);
  p.radius = p.sections.front().radius;
  p.inner_radius = p.sections.front().inner_radius;
  p.young_modulus = p.sections.front().young_modulus;
  p.density = p.sections.front().density;
  return p;
}

// piecewise-constant curvature runs along a section: {length [m], curvature [1/m]} from the tip
Section with_runs(Section c, std::initializer_list<std::pair<double, double>> runs) {
  c.shape = RestShape::kProfile;
  double s = 0.0;
  c.profile.push_back({0.0, runs.begin()->second});
  for (const auto& [len, kappa] : runs) {
    // a step in curvature over 0.2 mm keeps the profile piecewise linear
    if (s > 0.0) c.profile.push_back({s + 2e-4, kappa});
    s += len;
    c.profile.push_back({s, kappa});
  }
  c.profile.push_back({s + 2e-4, 0.0});
  return c;
}

// 0.035" guidewire: polyurethane-jacketed nitinol core (docs/physics-materials.md)
constexpr double kR035 = 0.5 * 0.035 * kInch;
// a 5 F catheter: OD 5/3 mm, ID 1.0 mm; soft tip, braided shaft
constexpr double kR5F = 0.5 * 5.0 * kFrench;
constexpr double kRi5F = 0.5e-3;

InstrumentParams catheter_5f(const char* name, Section tip_shape) {
  // 3 mm soft tip (Pebax 35D class, ~50 MPa); shaped distal part (Pebax 63D class, ~0.2 GPa,
  // no braid); braided shaft homogenized to ~1.2 GPa
  Section soft = sec(0.003, kR5F, kRi5F, 50e6, 1010.0, 0.002);
  tip_shape.radius = kR5F;
  tip_shape.inner_radius = kRi5F;
  tip_shape.young_modulus = 0.2e9;
  tip_shape.density = 1100.0;
  tip_shape.transition = 0.01;
  Section shaft = sec(0.5, kR5F, kRi5F, 1.2e9, 1400.0, 0.0);
  return device(name, 1.0, {soft, tip_shape, shaft});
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
  if (!std::isfinite(p.fine_spacing) || p.fine_spacing < 0.0)
    fail("fine_spacing", p.fine_spacing, "m", "must be >= 0");
  if (!std::isfinite(p.fine_length) || p.fine_length <= 0.0)
    fail("fine_length", p.fine_length, "m", "must be > 0");
  double total = 0.0;
  for (std::size_t j = 0; j < p.sections.size(); ++j) {
    const Section& c = p.sections[j];
    const std::string at = "sections[" + std::to_string(j) + "].";
    auto pos = [&](const char* f, double v, const char* unit) {
      if (!std::isfinite(v) || v <= 0.0) fail(at + f, v, unit, "must be > 0");
    };
    pos("length", c.length, "m");
    pos("radius", c.radius, "m");
    pos("young_modulus", c.young_modulus, "Pa");
    pos("density", c.density, "kg/m^3");
    if (!std::isfinite(c.inner_radius) || c.inner_radius < 0.0 || c.inner_radius >= c.radius)
      fail(at + "inner_radius", c.inner_radius, "m", "must be in [0, radius)");
    if (!std::isfinite(c.transition) || c.transition < 0.0)
      fail(at + "transition", c.transition, "m", "must be >= 0");
    if (!std::isfinite(c.angle) || std::abs(c.angle) > 4.0 * kPi)
      fail(at + "angle", c.angle, "rad", "must be in [-4 pi, 4 pi]");
    if (c.shape == RestShape::kAngled) {
      pos("bend_length", c.bend_length, "m");
      if (!std::isfinite(c.angle_distance) || c.angle_distance < 0.0)
        fail(at + "angle_distance", c.angle_distance, "m", "must be >= 0");
    }
    if (c.shape == RestShape::kJ) pos("j_radius", c.j_radius, "m");
    if (c.shape == RestShape::kProfile) {
      if (c.profile.size() < 2) fail(at + "profile size", c.profile.size(), "", "must be >= 2");
      for (std::size_t k = 0; k < c.profile.size(); ++k) {
        const auto& pt = c.profile[k];
        const std::string pk = at + "profile[" + std::to_string(k) + "]";
        if (!std::isfinite(pt.kappa)) fail(pk + ".kappa", pt.kappa, "1/m", "must be finite");
        if (!std::isfinite(pt.s) || (k == 0 ? pt.s != 0.0 : pt.s <= c.profile[k - 1].s))
          fail(pk + ".s", pt.s, "m", k == 0 ? "must be 0" : "must increase");
      }
    }
    if (j + 1 < p.sections.size()) total += c.length;
  }
  // the last section runs to the proximal end whatever its length: the others must fit
  if (total >= p.length)
    fail("sections length before the last", total, "m", "must be < instrument.length");
}

const char* rest_shape_name(RestShape s) noexcept {
  switch (s) {
    case RestShape::kStraight:
      return "straight";
    case RestShape::kAngled:
      return "angled";
    case RestShape::kJ:
      return "j";
    case RestShape::kProfile:
      return "profile";
  }
  return "straight";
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
  if (name == "guidewire-035-angled") {
    // hydrophilic angled 0.035" (Terumo Radifocus / Glidewire class): soft 3 cm distal core
    // taper, 45 deg bend centred 8 mm from the tip (a 6 mm limb beyond it, reaching ~5 mm off
    // the shaft's line: enough to miss a 10 mm ostium when turned away), stiff nitinol shaft
    const double ei_tip = 6.5e-6;    // [N m^2] 0.2 mm nitinol core + jacket
    const double ei_shaft = 2.3e-4;  // [N m^2] 0.5 mm nitinol core + jacket
    Section tip = sec(0.03, kR035, 0.0, e_for(ei_tip, kR035), 1420.0, 0.02);
    tip.shape = RestShape::kAngled;
    tip.angle = 45.0 * kDeg;
    tip.angle_distance = 0.008;
    tip.bend_length = 0.004;
    Section shaft = sec(1.0, kR035, 0.0, e_for(ei_shaft, kR035), 2830.0, 0.0);
    return device("guidewire-035-angled", 1.5, {tip, shaft});
  }
  if (name == "guidewire-035-j") {
    // PTFE-coated stainless 0.035" J wire (Bentson/Rosen class): 3 mm J over 180 deg on a
    // soft 6 cm distal coil, stainless shaft
    Section tip = sec(0.06, kR035, 0.0, e_for(1.5e-5, kR035), 7900.0, 0.02);
    tip.shape = RestShape::kJ;
    tip.j_radius = 0.003;
    tip.angle = kPi;
    Section shaft = sec(1.0, kR035, 0.0, e_for(3.0e-4, kR035), 7900.0, 0.0);
    return device("guidewire-035-j", 1.5, {tip, shaft});
  }
  if (name == "guidewire-035-stiff") {
    // stiff exchange wire (Amplatz Super Stiff class): 1 cm floppy straight tip, 5 cm taper,
    // stainless shaft of E_eff ~ 60 GPa over the full 0.035"
    Section tip = sec(0.01, kR035, 0.0, 2.0e9, 7900.0, 0.01);
    Section taper = sec(0.05, kR035, 0.0, 15.0e9, 7900.0, 0.02);
    Section shaft = sec(1.0, kR035, 0.0, 60.0e9, 7900.0, 0.0);
    return device("guidewire-035-stiff", 1.5, {tip, taper, shaft});
  }
  if (name == "guidewire-014") {
    // 0.014" coronary workhorse wire: 3 cm radiopaque coil tip on a 0.05 mm core, shaped by
    // the operator (here 40 deg over the distal 1.5 mm), stainless shaft
    const double r = 0.5 * 0.014 * kInch;
    Section tip = sec(0.03, r, 0.0, e_for(1.0e-7, r), 9000.0, 0.02);
    tip.shape = RestShape::kAngled;
    tip.angle = 40.0 * kDeg;
    tip.angle_distance = 0.0015;
    tip.bend_length = 0.0015;
    Section shaft = sec(1.0, r, 0.0, e_for(1.2e-4, r), 7900.0, 0.0);
    return device("guidewire-014", 1.5, {tip, shaft});
  }
  if (name == "catheter-5fr-vertebral") {
    // single 35 deg angle spread over 8 mm, centred 25 mm from the tip
    Section c = sec(0.05, 0, 0, 0, 0, 0);
    c.shape = RestShape::kAngled;
    c.angle = 35.0 * kDeg;
    c.angle_distance = 0.022;
    c.bend_length = 0.008;
    return catheter_5f("catheter-5fr-vertebral", c);
  }
  if (name == "catheter-5fr-berenstein") {
    // single 45 deg angle over 6 mm, centred 15 mm from the tip
    Section c = sec(0.05, 0, 0, 0, 0, 0);
    c.shape = RestShape::kAngled;
    c.angle = 45.0 * kDeg;
    c.angle_distance = 0.012;
    c.bend_length = 0.006;
    return catheter_5f("catheter-5fr-berenstein", c);
  }
  if (name == "catheter-5fr-cobra2") {
    // Cobra C2: 60 deg primary curve after 10 mm of tip, 25 mm limb, 80 deg secondary curve of
    // radius ~ 20 mm, all in one plane and one sense
    Section c = with_runs(
        sec(0.12, 0, 0, 0, 0, 0),
        {{0.007, 0.0}, {0.012, 60.0 * kDeg / 0.012}, {0.025, 0.0}, {0.028, 80.0 * kDeg / 0.028}});
    return catheter_5f("catheter-5fr-cobra2", c);
  }
  if (name == "catheter-5fr-simmons1") {
    // Simmons 1 (sidewinder): 25 mm tip limb, 180 deg primary curve of radius ~ 8 mm, 40 mm
    // limb, then a 60 deg reverse secondary curve
    Section c = with_runs(
        sec(0.15, 0, 0, 0, 0, 0),
        {{0.022, 0.0}, {0.025, kPi / 0.025}, {0.040, 0.0}, {0.030, -60.0 * kDeg / 0.030}});
    return catheter_5f("catheter-5fr-simmons1", c);
  }
  if (name == "catheter-5fr-pigtail") {
    // pigtail: a closed loop of ~ 10 mm diameter (1 turn, radius 5 mm) at the tip
    Section c = sec(0.05, 0, 0, 0, 0, 0);
    c.shape = RestShape::kJ;
    c.j_radius = 0.005;
    c.angle = 2.0 * kPi;
    return catheter_5f("catheter-5fr-pigtail", c);
  }
  if (name == "catheter-5fr-jr4") {
    // Judkins right 4: 90 deg primary curve of radius ~ 10 mm after a 10 mm tip, 40 mm limb,
    // 30 deg secondary curve in the same sense
    Section c = with_runs(
        sec(0.12, 0, 0, 0, 0, 0),
        {{0.007, 0.0}, {0.016, 90.0 * kDeg / 0.016}, {0.040, 0.0}, {0.020, 30.0 * kDeg / 0.020}});
    return catheter_5f("catheter-5fr-jr4", c);
  }
  if (name == "catheter-5fr-jl4") {
    // Judkins left 4: 180 deg primary curve of radius ~ 6 mm after a 7 mm tip, 40 mm between
    // the curves, 90 deg secondary curve in the same sense
    Section c =
        with_runs(sec(0.15, 0, 0, 0, 0, 0),
                  {{0.005, 0.0}, {0.019, kPi / 0.019}, {0.040, 0.0}, {0.030, 90.0 * kDeg / 0.030}});
    return catheter_5f("catheter-5fr-jl4", c);
  }
  std::ostringstream os;
  os << "unknown instrument preset '" << name << "'; known:";
  for (const auto& n : instrument_preset_names()) os << " " << n;
  throw std::invalid_argument(os.str());
}

std::vector<std::string> instrument_preset_names() {
  return {"catheter-5fr",          "catheter-5fr-berenstein", "catheter-5fr-cobra2",
          "catheter-5fr-jl4",      "catheter-5fr-jr4",        "catheter-5fr-pigtail",
          "catheter-5fr-simmons1", "catheter-5fr-vertebral",  "guidewire-014",
          "guidewire-035",         "guidewire-035-angled",    "guidewire-035-j",
          "guidewire-035-stiff",   "paper-catheter",          "paper-guidewire"};
}

}  // namespace af
