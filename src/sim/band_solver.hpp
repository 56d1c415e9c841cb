#pragma once
// Symmetric positive definite banded linear solver (L D L^T, lower band storage).
//
// Written by hand because Eigen has no banded Cholesky and the rod's system (3 DOF per node,
// bending couples nodes two apart: half-bandwidth 8) is small enough that a short in-place
// solver on preallocated storage beats pulling in LAPACK's dpbsv for it; it allocates nothing,
// which the haptic path requires. Cost: O(n kd^2) to factor, O(n kd) to solve.

#include <algorithm>
#include <cmath>
#include <span>

namespace af::detail {

/// View of a band matrix, lower band stored by columns (LAPACK's 'L' band layout): column j
/// holds A(i, j) for i in [j, j + kd] at band[j*(kd+1) + (i-j)], so that the entries the
/// factorization and both substitutions walk are contiguous. Entries past row n - 1 at the end
/// of the last columns are storage only.
struct BandView {
  double* band;
  int n;
  int kd;
  double& at(int i, int j) const noexcept {
    return band[static_cast<std::ptrdiff_t>(j) * (kd + 1) + (i - j)];
  }
};

/// Factors the band in place as A = L D L^T (L unit lower triangular, D diagonal; the square-
/// root-free Cholesky), with 1 / D(j) kept in place of each diagonal entry so that the solve
/// multiplies instead of dividing. Returns false when a pivot is not positive (matrix not SPD),
/// leaving the band partly overwritten.
///
/// Right-looking (column by column): once column j's pivot is known, its KD entries below are
/// scaled by it and their outer product is taken off the trailing KD x KD triangle. The work of
/// one column is independent and vectorizes; what chains the columns is one division and one
/// multiply-subtract per column, where the row-by-row (left-looking) order chained every entry
/// of a row on the one before.
template <int KD>
inline bool band_ldlt(const BandView& a) noexcept {
  static_assert(KD >= 1);
  constexpr int w = KD + 1;
  const int n = a.n;
  for (int j = 0; j < n; ++j) {
    double* col = a.band + static_cast<std::ptrdiff_t>(j) * w;  // col[t] = A(j + t, j)
    const double piv = col[0];
    if (!(piv > 0.0)) return false;
    const double inv = 1.0 / piv;
    col[0] = inv;
    const int m = std::min(KD, n - 1 - j);
    // A(j + t, j + u) -= L(j + t, j) D(j) L(j + u, j) = L(j + t, j) A(j + u, j), at cu[t - u]
    double a_col[KD];
    if (m == KD) {
      for (int t = 1; t <= KD; ++t) {
        a_col[t - 1] = col[t];
        col[t] *= inv;
      }
      for (int u = 1; u <= KD; ++u) {
        double* cu = col + u * w;
        const double au = a_col[u - 1];
        for (int t = u; t <= KD; ++t) cu[t - u] -= col[t] * au;
      }
    } else {
      for (int t = 1; t <= m; ++t) {
        a_col[t - 1] = col[t];
        col[t] *= inv;
      }
      for (int u = 1; u <= m; ++u) {
        double* cu = col + u * w;
        const double au = a_col[u - 1];
        for (int t = u; t <= m; ++t) cu[t - u] -= col[t] * au;
      }
    }
  }
  return true;
}

/// Solves L D L^T x = b in place (b becomes x) with the factor from band_ldlt<KD>. Both
/// substitutions run by columns, so that each unknown waits on one multiply-subtract of the
/// one before it, not on a sum over the band.
template <int KD>
inline void band_ldlt_solve(const BandView& l, double* b) noexcept {
  constexpr int w = KD + 1;
  const int n = l.n;
  // forward substitution L y = b
  for (int j = 0; j < n; ++j) {
    const double* col = l.band + static_cast<std::ptrdiff_t>(j) * w;
    const double y = b[j];
    const int m = std::min(KD, n - 1 - j);
    if (m == KD) {
      for (int t = 1; t <= KD; ++t) b[j + t] -= col[t] * y;
    } else {
      for (int t = 1; t <= m; ++t) b[j + t] -= col[t] * y;
    }
  }
  // back substitution L^T x = D^-1 y: x_j = y_j / D(j) - sum_{p > j} L(p, j) x_p, each sum
  // taking its terms as the x_p become known (p from the bottom up)
  for (int j = n - 1; j >= 0; --j) {
    const double* col = l.band + static_cast<std::ptrdiff_t>(j) * w;
    double sum = 0.0;
    const int m = std::min(KD, n - 1 - j);
    if (m == KD) {
      for (int t = KD; t >= 1; --t) sum += col[t] * b[j + t];
    } else {
      for (int t = m; t >= 1; --t) sum += col[t] * b[j + t];
    }
    b[j] = b[j] * col[0] - sum;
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
