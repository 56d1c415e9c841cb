#pragma once
// Linear solvers of the step: the rod's symmetric positive definite block-banded system
// (positions) and the symmetric tridiagonal one (twist). Both allocate nothing.

#include <Eigen/Core>
#include <Eigen/LU>
#include <cstddef>
#include <span>

namespace af::detail {

/// Symmetric positive definite block-banded system of the rod: one 3x3 block per node (x, y, z
/// of its position), coupled to the next node by a full 3x3 block (stretching, midpoint
/// contact, bending) and to the node after that by a diagonal one (bending alone: its stencil
/// is isotropic, coef_p coef_q I). Stored node by node, kBlockStride doubles per node:
///   [0, 9)   D_i = A(i, i), column-major (full: both triangles are written)
///   [9, 18)  B_i = A(i + 1, i), column-major
///   [18, 21) c_i = diagonal of A(i + 2, i)
/// B_i of the last node and c_i of the last two are storage only.
constexpr int kBlockStride = 24;

struct BlockBand {
  double* data;
  int n;  // nodes
  double* node(int i) const noexcept {
    return data + static_cast<std::ptrdiff_t>(i) * kBlockStride;
  }
  Eigen::Map<Eigen::Matrix3d> d(int i) const noexcept {
    return Eigen::Map<Eigen::Matrix3d>(node(i));
  }
  Eigen::Map<Eigen::Matrix3d> b(int i) const noexcept {
    return Eigen::Map<Eigen::Matrix3d>(node(i) + 9);
  }
  Eigen::Map<Eigen::Vector3d> c(int i) const noexcept {
    return Eigen::Map<Eigen::Vector3d>(node(i) + 18);
  }
};

/// One node of the forward substitution of block_ldlt_solve (node i's pivot block and its
/// couplings already final): y_i becomes z_i = S_i^-1 y_i, eliminated from nodes i + 1, i + 2.
inline void block_ldlt_forward_node(const BlockBand& l, double* r, int i) noexcept {
  using Eigen::Vector3d;
  const int n = l.n;
  auto v = [r](int j) { return Eigen::Map<Vector3d>(r + 3 * j); };
  // y_i = r_i - L(i, i-1) y_{i-1} - L(i, i-2) y_{i-2}; keep z_i = S_i^-1 y_i
  const Vector3d z = l.d(i) * v(i);
  v(i) = z;
  if (i + 1 < n) v(i + 1).noalias() -= l.b(i) * z;
  if (i + 2 < n) v(i + 2) -= l.c(i).cwiseProduct(z);
}

/// Factors the block band in place as A = L D L^T with 3x3 pivot blocks: D_i becomes the
/// inverse of its Schur complement S_i (exactly symmetric: its cofactors are), B_i and c_i stay
/// (L(i+1, i) = B_i S_i^-1 and L(i+2, i) = diag(c_i) S_i^-1 are applied from them in the solve).
/// Returns false when a pivot block is not positive definite (leading minors), leaving the storage
/// partly overwritten.
///
/// Written by hand over Eigen's fixed-size 3x3 blocks because Eigen has no banded Cholesky and
/// its sparse LDL^T indexes every entry indirectly (and the free block changes size with the
/// insertion). Per node: one 3x3 inverse (cofactors, one division) and four small products,
/// all in registers; the scalar band L D L^T it replaces read and wrote the whole 8 x 8
/// trailing triangle for each of the node's three columns, and chained three divisions.
/// With `r` (3 entries per node) it also runs the forward substitution of block_ldlt_solve on
/// r, node by node as the factor goes (block_ldlt_factor_solve).
inline bool block_ldlt(const BlockBand& a, double* r = nullptr) noexcept {
  using Eigen::Matrix3d;
  const int n = a.n;
  for (int i = 0; i < n; ++i) {
    auto di = a.d(i);
    // the lower triangle only (as updated below): rounding leaves B S^-1 B^T a few ulps from
    // symmetric, and an asymmetric pivot block would carry that on down the chain, amplified
    // where the Schur complements are small next to the entries they come from (the free tip)
    const Matrix3d s = di.selfadjointView<Eigen::Lower>();
    // Sylvester's criterion on the (symmetric) Schur complement
    const double m2 = s(0, 0) * s(1, 1) - s(0, 1) * s(0, 1);
    const double det = s.determinant();
    if (!(s(0, 0) > 0.0) || !(m2 > 0.0) || !(det > 0.0)) return false;
    const Matrix3d inv = s.inverse();
    di = inv;
    // node i's B_i and c_i are final here (B_i took its last update at node i - 1)
    if (r != nullptr) block_ldlt_forward_node(a, r, i);
    if (i + 1 >= n) break;
    const Matrix3d bi = a.b(i);
    const Matrix3d x = inv * bi.transpose();  // S_i^-1 B_i^T
    a.d(i + 1).noalias() -= bi * x;
    if (i + 2 >= n) continue;
    const Eigen::Vector3d ci = a.c(i);
    a.b(i + 1).noalias() -= ci.asDiagonal() * x;
    a.d(i + 2).noalias() -= (ci * ci.transpose()).cwiseProduct(inv);
  }
  return true;
}

/// The backward substitution of block_ldlt_solve, on the forward pass' result.
inline void block_ldlt_backward(const BlockBand& l, double* r) noexcept {
  using Eigen::Vector3d;
  const int n = l.n;
  auto v = [r](int i) { return Eigen::Map<Vector3d>(r + 3 * i); };
  // x_i = z_i - S_i^-1 (B_i^T x_{i+1} + c_i x_{i+2})
  for (int i = n - 2; i >= 0; --i) {
    Vector3d w = l.b(i).transpose() * v(i + 1);
    if (i + 2 < n) w += l.c(i).cwiseProduct(v(i + 2));
    v(i).noalias() -= l.d(i) * w;
  }
}

/// Solves A x = r in place (r becomes x; 3 entries per node) with the factor of block_ldlt.
inline void block_ldlt_solve(const BlockBand& l, double* r) noexcept {
  for (int i = 0; i < l.n; ++i) block_ldlt_forward_node(l, r, i);
  block_ldlt_backward(l, r);
}

/// block_ldlt and block_ldlt_solve in one: each node's forward substitution runs as soon as its
/// pivot is factored, so the two chains overlap instead of running one after the other. The
/// same operations in the same order: factor and solution are bit for bit those of the two
/// calls. Returns false (r partly overwritten) where block_ldlt would.
inline bool block_ldlt_factor_solve(const BlockBand& a, double* r) noexcept {
  if (!block_ldlt(a, r)) return false;
  block_ldlt_backward(a, r);
  return true;
}

/// Solves a symmetric tridiagonal system (diag d, off-diagonal e[i] = A(i, i+1)) in place by
/// LDL^T (Thomas). `d` and `b` are overwritten; b becomes x. Returns false on a zero pivot.
inline bool tridiag_solve(std::span<double> d, std::span<double> e, std::span<double> b) noexcept {
  const int n = static_cast<int>(d.size());
  // the forward pass keeps each pivot's reciprocal in d, so that the backward pass multiplies
  // (its chain has no division)
  for (int i = 1; i < n; ++i) {
    if (d[i - 1] == 0.0) return false;
    const double inv = 1.0 / d[i - 1];
    const double m = e[i - 1] * inv;
    d[i] -= m * e[i - 1];
    b[i] -= m * b[i - 1];
    d[i - 1] = inv;
  }
  if (n == 0 || d[n - 1] == 0.0) return n == 0;
  d[n - 1] = 1.0 / d[n - 1];
  b[n - 1] *= d[n - 1];
  for (int i = n - 2; i >= 0; --i) b[i] = (b[i] - e[i] * b[i + 1]) * d[i];
  return true;
}

}  // namespace af::detail
