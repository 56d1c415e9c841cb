#pragma once
// Symmetric positive definite banded linear solver (Cholesky, L L^T, lower band storage).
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

/// Factors the band in place into its Cholesky factor L. Returns false when a pivot is not
/// positive (matrix not SPD), leaving the band partly overwritten.
///
/// Right-looking (column by column): once column j's pivot is known, its kd entries below are
/// divided by it and their outer product is taken off the trailing kd x kd triangle. The
/// divisions and updates of one column are independent of each other, so they pipeline (and
/// vectorize), where the row-by-row (left-looking) order chains every entry of a row on the one
/// before. Each entry receives the same updates in the same order (columns p = i - kd, ..., j - 1,
/// then the division), so the factor is bit for bit the row-by-row one.
template <int KD>
inline bool band_cholesky_fixed(double* band, int n) noexcept {
  constexpr int w = KD + 1;
  for (int j = 0; j < n; ++j) {
    double* col = band + static_cast<std::ptrdiff_t>(j) * w;  // col[t] = A(j + t, j)
    const double piv = col[0];
    if (!(piv > 0.0)) return false;
    const double d = std::sqrt(piv);
    col[0] = d;
    const int m = std::min(KD, n - 1 - j);
    if (m == KD) {
      for (int t = 1; t <= KD; ++t) col[t] /= d;
      // column j + u: A(j + t, j + u) at cu[t - u]
      for (int u = 1; u <= KD; ++u) {
        double* cu = col + u * w;
        const double lu = col[u];
        for (int t = u; t <= KD; ++t) cu[t - u] -= col[t] * lu;
      }
    } else {
      for (int t = 1; t <= m; ++t) col[t] /= d;
      for (int u = 1; u <= m; ++u) {
        double* cu = col + u * w;
        const double lu = col[u];
        for (int t = u; t <= m; ++t) cu[t - u] -= col[t] * lu;
      }
    }
  }
  return true;
}

/// Solves L L^T x = b in place (b becomes x) with the factor from band_cholesky_fixed.
/// Forward substitution runs by columns (y_j is final once the rows above have subtracted
/// their part, in the row order), back substitution by rows: both in the row-by-row order.
template <int KD>
inline void band_solve_fixed(const double* band, int n, double* b) noexcept {
  constexpr int w = KD + 1;
  // forward substitution L y = b
  for (int j = 0; j < n; ++j) {
    const double* col = band + static_cast<std::ptrdiff_t>(j) * w;
    const double y = b[j] / col[0];
    b[j] = y;
    const int m = std::min(KD, n - 1 - j);
    if (m == KD) {
      for (int t = 1; t <= KD; ++t) b[j + t] -= col[t] * y;
    } else {
      for (int t = 1; t <= m; ++t) b[j + t] -= col[t] * y;
    }
  }
  // back substitution L^T x = y: x_i = (y_i - sum_{p > i} L(p, i) x_p) / L(i, i)
  for (int i = n - 1; i >= 0; --i) {
    const double* col = band + static_cast<std::ptrdiff_t>(i) * w;
    double sum = b[i];
    const int m = std::min(KD, n - 1 - i);
    if (m == KD) {
      for (int t = 1; t <= KD; ++t) sum -= col[t] * b[i + t];
    } else {
      for (int t = 1; t <= m; ++t) sum -= col[t] * b[i + t];
    }
    b[i] = sum / col[0];
  }
}

/// Row-by-row (left-looking) Cholesky of any half-bandwidth, in place: the reference order.
/// Returns false when a pivot is not positive.
inline bool band_cholesky_rows(const BandView& a) noexcept {
  for (int i = 0; i < a.n; ++i) {
    const int j0 = std::max(0, i - a.kd);
    for (int j = j0; j <= i; ++j) {
      const int p0 = std::max(j0, j - a.kd);
      double sum = a.at(i, j);
      for (int p = p0; p < j; ++p) sum -= a.at(i, p) * a.at(j, p);
      if (i == j) {
        if (!(sum > 0.0)) return false;
        a.at(i, i) = std::sqrt(sum);
      } else {
        a.at(i, j) = sum / a.at(j, j);
      }
    }
  }
  return true;
}

/// Row-by-row solve of L L^T x = b in place with the factor of band_cholesky_rows.
inline void band_solve_rows(const BandView& l, double* b) noexcept {
  // forward substitution L y = b
  for (int i = 0; i < l.n; ++i) {
    double sum = b[i];
    for (int p = std::max(0, i - l.kd); p < i; ++p) sum -= l.at(i, p) * b[p];
    b[i] = sum / l.at(i, i);
  }
  // back substitution L^T x = y
  for (int i = l.n - 1; i >= 0; --i) {
    double sum = b[i];
    const int p1 = std::min(l.n - 1, i + l.kd);
    for (int p = i + 1; p <= p1; ++p) sum -= l.at(p, i) * b[p];
    b[i] = sum / l.at(i, i);
  }
}

/// Factors the band in place into its Cholesky factor L: the unrolled path for the rod's
/// kd = 8, the row-by-row one otherwise (both give the same bits). Returns false when a pivot is
/// not positive (matrix not SPD), leaving the band partly overwritten.
inline bool band_cholesky(const BandView& a) noexcept {
  return a.kd == 8 ? band_cholesky_fixed<8>(a.band, a.n) : band_cholesky_rows(a);
}

/// Solves L L^T x = b in place (b becomes x) with the factor from band_cholesky.
inline void band_solve(const BandView& l, double* b) noexcept {
  if (l.kd == 8) {
    band_solve_fixed<8>(l.band, l.n, b);
  } else {
    band_solve_rows(l, b);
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
