#pragma once
/// Inverse-variance weighted fusion of the component forces (paper §IV.A, eq. 12-16).

#include <array>
#include <optional>
#include <string>

namespace af {

/// Component order everywhere: collision, friction, blood, viscous.
enum class Component : int { kCollision = 0, kFriction = 1, kBlood = 2, kViscous = 3 };
constexpr int kNumComponents = 4;
/// "collision", "friction", "blood", "viscous"
const char* component_name(int component_index) noexcept;

/// Fusion weights W_i (sum 1 over the used components, 0 for unused ones) and, when they came
/// from variances, the minimum total variance of eq. (15).
struct FusionWeights {
  std::array<double, kNumComponents> w{0.856, 0.144, 0.0, 0.0};  ///< paper §V
  std::array<bool, kNumComponents> used{true, true, false, false};
  std::optional<double> sigma2_min;  ///< [N^2] eq. (15), when known
  std::string source = "paper";      ///< "paper", "variances", "given", or a file name
  /// [-] calibrated scale of each component against its own reference (1: none); what the hand
  /// feels applies it to the component's motion-dependent share of the proximal reaction
  /// (calc_hand_force, docs/physics.md "What the hand feels")
  std::array<double, kNumComponents> component_gains{1.0, 1.0, 1.0, 1.0};
};

/// Weights from variances sigma_i^2 [N^2] of the used components (eq. 16) and sigma^2_min
/// (eq. 15). Throws std::invalid_argument when a used variance is not finite and > 0, or no
/// component is used.
FusionWeights weights_from_variances(const std::array<double, kNumComponents>& variance,
                                     const std::array<bool, kNumComponents>& used);

/// Weights given directly; they are checked (finite, >= 0, sum 1 within 1e-9 over the used
/// components) and stored unnormalized; weights of unused components are ignored and stored as
/// 0. Throws std::invalid_argument otherwise.
FusionWeights weights_given(const std::array<double, kNumComponents>& w,
                            const std::array<bool, kNumComponents>& used);

/// Total variance of a weight set, sigma^2 = sum W_i^2 sigma_i^2 (eq. 14) [N^2].
double calc_total_variance(const std::array<double, kNumComponents>& w,
                           const std::array<double, kNumComponents>& variance,
                           const std::array<bool, kNumComponents>& used) noexcept;

/// F_z = sum W_i F_i (eq. 12) [N] over the used components (unused ones may be NaN, e.g. blood
/// in a reference trace). Returns 0 when a used force or weight is not finite (haptic path).
double calc_fused_force(const FusionWeights& weights,
                        const std::array<double, kNumComponents>& f) noexcept;

/// Largest component gain calc_hand_force applies (a larger calibrated gain is clamped here).
constexpr double kMaxHandGain = 4.0;

/// The force commanded to the hand (docs/physics.md "What the hand feels") [N], > 0 resists
/// insertion: the rod's axial reaction at the driven end, with each used component's
/// motion-dependent share (`motion_parts`, the part of its contribution to f_proximal that
/// vanishes when the rod is at rest: contact damping, friction, drag of the rod's own velocity)
/// scaled by its calibrated gain:
///   F_hand = f_proximal + sum_i (g_i - 1) motion_parts_i,  g_i = clamp(component_gains_i, 0, 4).
/// At rest it equals f_proximal; a gain of 1 leaves a component as simulated. Unused components
/// and non-finite parts or gains are left as simulated. A non-finite f_proximal gives 0.
/// noexcept and allocation-free (haptic path).
double calc_hand_force(double f_proximal, const std::array<double, kNumComponents>& motion_parts,
                       const FusionWeights& weights) noexcept;

}  // namespace af
