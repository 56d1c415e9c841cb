#pragma once
// Symmetric positive definite banded linear solver (Cholesky, L L^T, lower band storage).
//
// Written by hand because Eigen has no banded Cholesky and the rod's system (3 DOF per node,
// bending couples nodes two apart: half-bandwidth 8) is small enough that a 40-line in-place
// solver on preallocated storage beats pulling in LAPACK's dpbsv for it; it allocates nothing,
// which the haptic path requires. Cost: O(n kd^2) to factor, O(n kd) to solve.

#include <algorithm>
#include <cmath>
#include <span>

namespace af::detail {

/// View of a band matrix: row i holds A(i, j) for j in [i - kd, i] at band[i*(kd+1) + (i-j)].
struct BandView {
  double* band;
  int n;
  int kd;
  double& at(int i, int j) const noexcept { return band[i * (kd + 1) + (i - j)]; }
};

/// Factors the band in place into its Cholesky factor L. Returns false when a pivot is not
/// positive (matrix not SPD), leaving the band partly overwritten.
inline bool band_cholesky(const BandView& a) noexcept {
  // row i of the factor is stored at row_i[i - p] for p in [i - kd, i]: dot products of two rows
  // run backwards through memory with unit stride
  const int w = a.kd + 1;
  for (int i = 0; i < a.n; ++i) {
    double* row_i = a.band + static_cast<std::ptrdiff_t>(i) * w;
    const int j0 = std::max(0, i - a.kd);
    for (int j = j0; j <= i; ++j) {
      const double* row_j = a.band + static_cast<std::ptrdiff_t>(j) * w;
      const int p0 = std::max(j0, j - a.kd);
      double sum = row_i[i - j];
      for (int p = p0; p < j; ++p) sum -= row_i[i - p] * row_j[j - p];
      if (i == j) {
        if (!(sum > 0.0)) return false;
        row_i[0] = std::sqrt(sum);
      } else {
        row_i[i - j] = sum / row_j[0];
      }
    }
  }
  return true;
}

/// Solves L L^T x = b in place (b becomes x) with the factor from band_cholesky.
inline void band_solve(const BandView& l, double* b) noexcept {
  const int w = l.kd + 1;
  // forward substitution L y = b
  for (int i = 0; i < l.n; ++i) {
    const double* row_i = l.band + static_cast<std::ptrdiff_t>(i) * w;
    double sum = b[i];
    for (int p = std::max(0, i - l.kd); p < i; ++p) sum -= row_i[i - p] * b[p];
    b[i] = sum / row_i[0];
  }
  // back substitution L^T x = y
  for (int i = l.n - 1; i >= 0; --i) {
    double sum = b[i];
    const int p1 = std::min(l.n - 1, i + l.kd);
    for (int p = i + 1; p <= p1; ++p)
      sum -= l.band[static_cast<std::ptrdiff_t>(p) * w + (p - i)] * b[p];
    b[i] = sum / l.band[static_cast<std::ptrdiff_t>(i) * w];
  }
}

/// Solves a symmetric tridiagonal system (diag d, off-diagonal e[i] = A(i, i+1)) in place by
/// LDL^T (Thomas). `d` and `b` are overwritten; b becomes x. Returns false on a zero pivot.
inline bool tridiag_solve(std::span<double> d, std::span<double> e, std::span<double> b) noexcept {
  const int n = static_cast<int>(d.size());
  for (int i = 1; i < n; ++i) {
    if (d[i - 1] == 0.0) return false;
    const double m = e[i - 1] / d[i - 1];
    d[i] -= m * e[i - 1];
    b[i] -= m * b[i - 1];
  }
  if (n == 0 || d[n - 1] == 0.0) return n == 0;
  b[n - 1] /= d[n - 1];
  for (int i = n - 2; i >= 0; --i) b[i] = (b[i] - e[i] * b[i + 1]) / d[i];
  return true;
}

}  // namespace af::detail
