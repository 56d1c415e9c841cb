// Inverse-variance weighted fusion, paper §IV.A eq. (12)-(16).
#include "angioforce/fusion/fusion.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace af {

const char* component_name(int component_index) noexcept {
  switch (component_index) {
    case 0:
      return "collision";
    case 1:
      return "friction";
    case 2:
      return "blood";
    case 3:
      return "viscous";
    default:
      return "unknown";
  }
}

FusionWeights weights_from_variances(const std::array<double, kNumComponents>& variance,
                                     const std::array<bool, kNumComponents>& used) {
  // check every used variance and sum the inverse variances (denominator of eq. 15-16)
  double inv_sum = 0.0;
  int n_used = 0;
  for (int i = 0; i < kNumComponents; ++i) {
    if (!used[i]) continue;
    const double s2 = variance[i];
    if (!std::isfinite(s2) || s2 <= 0.0) {
      std::ostringstream os;
      os << "fusion: variance of '" << component_name(i) << "' = " << s2
         << " N^2 must be finite and > 0";
      throw std::invalid_argument(os.str());
    }
    inv_sum += 1.0 / s2;
    ++n_used;
  }
  if (n_used == 0) throw std::invalid_argument("fusion: no component is used");
  if (!std::isfinite(inv_sum))
    throw std::invalid_argument("fusion: inverse variances overflow (a variance is too small)");

  // W_i = 1 / (sigma_i^2 sum_k 1/sigma_k^2) (eq. 16), sigma^2_min = 1 / sum 1/sigma_k^2 (eq. 15)
  FusionWeights out;
  out.used = used;
  for (int i = 0; i < kNumComponents; ++i) out.w[i] = used[i] ? 1.0 / (variance[i] * inv_sum) : 0.0;
  out.sigma2_min = 1.0 / inv_sum;
  out.source = "variances";
  return out;
}

FusionWeights weights_given(const std::array<double, kNumComponents>& w,
                            const std::array<bool, kNumComponents>& used) {
  // each used weight finite and >= 0, together summing to 1 (eq. 13); unused ones stored as 0
  double sum = 0.0;
  int n_used = 0;
  for (int i = 0; i < kNumComponents; ++i) {
    if (!used[i]) continue;
    if (!std::isfinite(w[i]) || w[i] < 0.0) {
      std::ostringstream os;
      os << "fusion: weight of '" << component_name(i) << "' = " << w[i]
         << " must be finite and >= 0";
      throw std::invalid_argument(os.str());
    }
    sum += w[i];
    ++n_used;
  }
  if (n_used == 0) throw std::invalid_argument("fusion: no component is used");
  if (std::abs(sum - 1.0) > 1e-9) {
    std::ostringstream os;
    os.precision(12);
    os << "fusion: used weights sum to " << sum << ", must sum to 1 (eq. 13) within 1e-9";
    throw std::invalid_argument(os.str());
  }
  FusionWeights out;
  out.used = used;
  for (int i = 0; i < kNumComponents; ++i) out.w[i] = used[i] ? w[i] : 0.0;
  out.sigma2_min.reset();
  out.source = "given";
  return out;
}

double calc_total_variance(const std::array<double, kNumComponents>& w,
                           const std::array<double, kNumComponents>& variance,
                           const std::array<bool, kNumComponents>& used) noexcept {
  // sigma^2 = sum W_i^2 sigma_i^2 (eq. 14)
  double s2 = 0.0;
  for (int i = 0; i < kNumComponents; ++i)
    if (used[i]) s2 += w[i] * w[i] * variance[i];
  return s2;
}

double calc_fused_force(const FusionWeights& weights,
                        const std::array<double, kNumComponents>& f) noexcept {
  // F_z = sum W_i F_i (eq. 12) over the used components; a non-finite input gives 0
  double fz = 0.0;
  for (int i = 0; i < kNumComponents; ++i) {
    if (!weights.used[i]) continue;
    if (!std::isfinite(f[i]) || !std::isfinite(weights.w[i])) return 0.0;
    fz += weights.w[i] * f[i];
  }
  return std::isfinite(fz) ? fz : 0.0;
}

double calc_hand_force(double f_proximal, const std::array<double, kNumComponents>& motion_parts,
                       const FusionWeights& weights) noexcept {
  // the physical reaction, plus the calibrated correction of each component's motion share
  if (!std::isfinite(f_proximal)) return 0.0;
  double f = f_proximal;
  for (int i = 0; i < kNumComponents; ++i) {
    const double g = weights.component_gains[i];
    const double part = motion_parts[i];
    if (!weights.used[i] || !std::isfinite(g) || !std::isfinite(part)) continue;
    f += (std::clamp(g, 0.0, kMaxHandGain) - 1.0) * part;
  }
  return std::isfinite(f) ? f : 0.0;
}

}  // namespace af
