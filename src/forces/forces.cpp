// The paper's four seed force models (§III) as pure kernels. Each returns 0 for input that has no
// physical meaning (non-finite values, negative lengths or moduli, no annulus) so that a bad
// sample can never inject NaN or a huge value into the haptic path; see forces.hpp.
#include "angioforce/forces/forces.hpp"

#include <cmath>

#include "angioforce/math.hpp"

namespace af {

namespace {
inline bool finite(double a) noexcept { return std::isfinite(a); }
}  // namespace

double calc_wall_stiffness(double wall_modulus, double contact_area,
                           double wall_thickness) noexcept {
  // K = E S / X (eq. 2); a wall of no thickness or a negative modulus/area has no stiffness
  if (!finite(wall_modulus) || !finite(contact_area) || !finite(wall_thickness)) return 0.0;
  if (wall_modulus < 0.0 || contact_area < 0.0 || wall_thickness <= 0.0) return 0.0;
  const double k = wall_modulus * contact_area / wall_thickness;
  return finite(k) ? k : 0.0;
}

double calc_collision_force(double deformation, double deformation_rate, double stiffness,
                            double damping) noexcept {
  // spring-damper of eq. (1) acting only while the wall is deformed; the wall can push, not pull
  if (!finite(deformation) || !finite(deformation_rate) || !finite(stiffness) || !finite(damping))
    return 0.0;
  if (deformation <= 0.0 || stiffness < 0.0 || damping < 0.0) return 0.0;
  const double f = stiffness * deformation + damping * deformation_rate;
  return (f > 0.0 && finite(f)) ? f : 0.0;
}

double calc_friction_force(double mu, double normal_force, double sliding_speed,
                           double stick_velocity) noexcept {
  // Coulomb mu F_c (eq. 3), smoothed through zero sliding speed: s / sqrt(s^2 + v0^2)
  if (!finite(mu) || !finite(normal_force) || !finite(sliding_speed) || !finite(stick_velocity))
    return 0.0;
  if (mu <= 0.0 || normal_force <= 0.0 || stick_velocity < 0.0) return 0.0;
  const double s = std::abs(sliding_speed);
  if (s == 0.0) return 0.0;
  const double shape = s / std::hypot(s, stick_velocity);  // in (0, 1]
  return mu * normal_force * shape;
}

double calc_poiseuille_resistance(double viscosity, double segment_length,
                                  double lumen_radius) noexcept {
  // R_B = dP / Q = 8 eta l / (pi R^4), eq. (7)-(8) (eq. 9's 4 pi is a misprint, docs/architecture.md §3)
  if (!finite(viscosity) || !finite(segment_length) || !finite(lumen_radius)) return 0.0;
  if (viscosity < 0.0 || segment_length < 0.0 || lumen_radius <= 0.0) return 0.0;
  const double r2 = lumen_radius * lumen_radius;
  const double rb = 8.0 * viscosity * segment_length / (kPi * r2 * r2);
  return finite(rb) ? rb : 0.0;
}

double calc_blood_force(double viscosity, double segment_length, double lumen_radius,
                        double flow_rate, double instrument_area) noexcept {
  // F_b = dP S with dP = R_B Q: signed like Q (along the flow)
  if (!finite(flow_rate) || !finite(instrument_area) || instrument_area < 0.0) return 0.0;
  const double f = calc_poiseuille_resistance(viscosity, segment_length, lumen_radius) * flow_rate *
                   instrument_area;
  return finite(f) ? f : 0.0;
}

double calc_mean_blood_velocity(double flow_rate, double lumen_radius,
                                double instrument_radius) noexcept {
  // Q over the annulus pi (R^2 - r^2); no annulus (r >= R) carries no flow: 0
  if (!finite(flow_rate) || !finite(lumen_radius) || !finite(instrument_radius)) return 0.0;
  if (lumen_radius <= 0.0 || instrument_radius < 0.0 || instrument_radius >= lumen_radius)
    return 0.0;
  const double annulus =
      kPi * (lumen_radius * lumen_radius - instrument_radius * instrument_radius);
  const double v = flow_rate / annulus;
  return finite(v) ? v : 0.0;
}

double calc_viscous_force(double stokes_k, double viscosity, double relative_speed,
                          double length) noexcept {
  // F_v = k eta v l (eq. 10-11): linear in v, signed like v
  if (!finite(stokes_k) || !finite(viscosity) || !finite(relative_speed) || !finite(length))
    return 0.0;
  if (stokes_k < 0.0 || viscosity < 0.0 || length < 0.0) return 0.0;
  const double f = stokes_k * viscosity * relative_speed * length;
  return finite(f) ? f : 0.0;
}

}  // namespace af
