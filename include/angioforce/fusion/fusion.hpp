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

}  // namespace af
