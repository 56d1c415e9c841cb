#pragma once
/// The paper's four seed force models (§III), as pure functions of one contact element or one
/// immersed tube segment. Everything in SI. docs/architecture.md §3 explains how we read the paper.
///
/// All functions are pure, noexcept and allocation-free (haptic path). Input without physical
/// meaning returns 0 rather than NaN or an error: any non-finite argument, a negative modulus,
/// viscosity, area, length or coefficient, a radius <= 0, and, for the mean blood velocity, an
/// instrument that fills the lumen (r >= R: no annulus, no flow past it). The same holds for a
/// result that overflows. The caller sees 0 and keeps the loop alive; faults are its business.

namespace af {

/// Parameters of the collision model (paper eq. 1-2).
struct CollisionParams {
  double wall_modulus = 5.0e3;      ///< [Pa] E of the vessel wall (paper: 5 kPa)
  double max_deformation = 3.0e-3;  ///< [m] dX beyond which the wall is stiff (paper: 3 mm)
  /// [-] damping of an element as a fraction of its critical damping 2 sqrt(K m)
  double damping_ratio = 1.0;
  /// [N/m per m of rod] stiffness of the wall beyond max_deformation, per unit rod length
  double stiff_wall_stiffness = 1.0e6;
};

/// Friction model (paper eq. 3-4).
struct FrictionParams {
  double mu = 0.1;                 ///< [-] Coulomb coefficient (paper gives none)
  double stick_velocity = 1.0e-4;  ///< [m/s] regularization: below this, friction is viscous
};

/// Blood-flow resistance (paper eq. 5-9, with eq. 9 read as 8 eta l / (pi R^4)).
struct BloodParams {
  double viscosity = 4.16e-3;  ///< [Pa s] eta (paper: "4.16 kPa s/L")
};

/// Viscous drag (paper eq. 10-11).
struct ViscousParams {
  double stokes_k = 6.0 * 3.14159265358979323846;  ///< [-] k, 6 pi for a sphere
};

struct ForceParams {
  CollisionParams collision;
  FrictionParams friction;
  BloodParams blood;
  ViscousParams viscous;
};

/// Contact stiffness of one element, K = E S / X (paper eq. 2) [N/m].
/// `contact_area` S [m^2] (the paper uses pi r^2), `wall_thickness` X [m]; X <= 0 gives 0.
double calc_wall_stiffness(double wall_modulus, double contact_area,
                           double wall_thickness) noexcept;

/// Collision force of one element (paper eq. 1): F_c = K dX + D d(dX)/dt, clamped at >= 0.
/// `deformation` dX [m] (<= 0: no contact), `deformation_rate` [m/s], K [N/m], D [N s/m].
/// The 3 mm cap of dX and the stiff wall beyond it are the contact model's (sim), not this one's.
double calc_collision_force(double deformation, double deformation_rate, double stiffness,
                            double damping) noexcept;

/// Friction magnitude of one element, F_f = mu F_c (paper eq. 3), regularized so that at a
/// sliding speed far below `stick_velocity` it grows linearly: mu F_c * s / sqrt(s^2 + v0^2).
/// Returns a magnitude in [0, mu F_c] (|s| is used); 0 at s = 0; v0 = 0 gives plain Coulomb.
double calc_friction_force(double mu, double normal_force, double sliding_speed,
                           double stick_velocity) noexcept;

/// Poiseuille resistance of a tube segment, R_B = 8 eta l / (pi R^4) (paper eq. 7-8) [Pa s/m^3].
double calc_poiseuille_resistance(double viscosity, double segment_length,
                                  double lumen_radius) noexcept;

/// Blood-flow force on the instrument in one segment: F_b = dP S = R_B Q S [N] (paper eq. 8).
/// Signed like `flow_rate` Q [m^3/s] (positive along the flow); `instrument_area` S [m^2].
double calc_blood_force(double viscosity, double segment_length, double lumen_radius,
                        double flow_rate, double instrument_area) noexcept;

/// Mean blood velocity in the annulus between lumen and instrument, Q / (pi (R^2 - r^2)) [m/s].
/// Signed like Q; 0 when r >= R (the instrument fills the lumen: no annulus).
double calc_mean_blood_velocity(double flow_rate, double lumen_radius,
                                double instrument_radius) noexcept;

/// Stokes drag F_v = k eta v l (paper eq. 10-11) [N]; `relative_speed` v [m/s], length l [m].
/// Signed like v; the caller applies it against the relative motion.
double calc_viscous_force(double stokes_k, double viscosity, double relative_speed,
                          double length) noexcept;

}  // namespace af
