// The rod's block-banded SPD solver (src/sim/band_solver.hpp) against Eigen's dense Cholesky:
// 3x3 blocks per node, a full block to the next node and a diagonal one to the node after.
#include "band_solver.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstring>
#include <random>
#include <vector>

namespace {

using af::detail::BlockBand;
using af::detail::kBlockStride;

// a random SPD block band (diagonally dominant), as dense and as blocks
struct Problem {
  Eigen::MatrixXd dense;
  std::vector<double> band;
  Eigen::VectorXd rhs;
};

Problem make_problem(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int nd = 3 * n;
  Problem p;
  p.dense = Eigen::MatrixXd::Zero(nd, nd);
  for (int i = 0; i < n; ++i) {
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < r; ++q)
        p.dense(3 * i + r, 3 * i + q) = p.dense(3 * i + q, 3 * i + r) = u(rng);
    if (i + 1 < n)
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 3; ++q)
          p.dense(3 * (i + 1) + r, 3 * i + q) = p.dense(3 * i + q, 3 * (i + 1) + r) = u(rng);
    if (i + 2 < n)
      for (int r = 0; r < 3; ++r)
        p.dense(3 * (i + 2) + r, 3 * i + r) = p.dense(3 * i + r, 3 * (i + 2) + r) = u(rng);
  }
  // at most 2 + 3 + 3 + 1 + 1 = 10 off-diagonal entries of size <= 1 in a row
  for (int r = 0; r < nd; ++r) p.dense(r, r) = 11.0 + u(rng);
  p.band.assign(static_cast<std::size_t>(n) * kBlockStride, 0.0);
  const BlockBand v{p.band.data(), n};
  for (int i = 0; i < n; ++i) {
    v.d(i) = p.dense.block<3, 3>(3 * i, 3 * i);
    if (i + 1 < n) v.b(i) = p.dense.block<3, 3>(3 * (i + 1), 3 * i);
    if (i + 2 < n) v.c(i) = p.dense.block<3, 3>(3 * (i + 2), 3 * i).diagonal();
  }
  p.rhs = Eigen::VectorXd::NullaryExpr(nd, [&](Eigen::Index) { return u(rng); });
  return p;
}

// node counts 1 and 2 (no second coupling), and longer chains
class BandSolver : public ::testing::TestWithParam<int> {};

TEST_P(BandSolver, MatchesDenseSolve) {
  const int n = GetParam();
  const Problem p = make_problem(n, 7u + n);
  std::vector<double> band = p.band;
  const BlockBand v{band.data(), n};
  ASSERT_TRUE(af::detail::block_ldlt(v));
  Eigen::VectorXd x = p.rhs;
  af::detail::block_ldlt_solve(v, x.data());
  const Eigen::VectorXd ref = p.dense.llt().solve(p.rhs);
  // expected: the dense solution; tolerance: a few ulps times the condition (about 3 here)
  EXPECT_LE((x - ref).lpNorm<Eigen::Infinity>(), 1e-13 * ref.lpNorm<Eigen::Infinity>());
  // and the residual of the original system
  EXPECT_LE((p.dense * x - p.rhs).lpNorm<Eigen::Infinity>(),
            1e-13 * p.rhs.lpNorm<Eigen::Infinity>());
}

INSTANTIATE_TEST_SUITE_P(Sizes, BandSolver, ::testing::Values(1, 2, 3, 5, 30, 200, 1024));

TEST(BandSolverTest, RejectsMatrixThatIsNotPositiveDefinite) {
  Problem p = make_problem(40, 3u);
  const BlockBand v{p.band.data(), 40};
  v.d(20)(1, 1) = -1.0;  // expected: a pivot block that is not positive definite at node 20
  EXPECT_FALSE(af::detail::block_ldlt(v));
}

TEST(BandSolverTest, SameInputSameBits) {
  // the step must be bit-for-bit repeatable: two solves of one system agree exactly
  const Problem p = make_problem(300, 21u);
  std::vector<double> b1 = p.band, b2 = p.band;
  Eigen::VectorXd x1 = p.rhs, x2 = p.rhs;
  ASSERT_TRUE(af::detail::block_ldlt(BlockBand{b1.data(), 300}));
  ASSERT_TRUE(af::detail::block_ldlt(BlockBand{b2.data(), 300}));
  af::detail::block_ldlt_solve(BlockBand{b1.data(), 300}, x1.data());
  af::detail::block_ldlt_solve(BlockBand{b2.data(), 300}, x2.data());
  EXPECT_EQ(0, std::memcmp(x1.data(), x2.data(), 900 * sizeof(double)));
}

TEST_P(BandSolver, OnePassFactorSolveGivesTheSameBits) {
  // the step's one-pass factor + forward substitution runs the same operations in the same
  // order as block_ldlt then block_ldlt_solve: expected equal factor and solution, bit for bit
  const int n = GetParam();
  const Problem p = make_problem(n, 31u + n);
  std::vector<double> b1 = p.band, b2 = p.band;
  Eigen::VectorXd x1 = p.rhs, x2 = p.rhs;
  ASSERT_TRUE(af::detail::block_ldlt(BlockBand{b1.data(), n}));
  af::detail::block_ldlt_solve(BlockBand{b1.data(), n}, x1.data());
  ASSERT_TRUE(af::detail::block_ldlt_factor_solve(BlockBand{b2.data(), n}, x2.data()));
  EXPECT_EQ(0, std::memcmp(b1.data(), b2.data(), b1.size() * sizeof(double)));
  EXPECT_EQ(0, std::memcmp(x1.data(), x2.data(), static_cast<std::size_t>(3 * n) * sizeof(double)));
}

}  // namespace

namespace {

TEST(TridiagSolveTest, MatchesDenseSolve) {
  // the twist's symmetric tridiagonal solve against Eigen's dense LU on a random diagonally
  // dominant system; expected: the dense solution to a few ulps times the condition (about 2)
  constexpr int n = 257;
  std::mt19937 rng(5u);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> d(n), e(n, 0.0), b(n);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd r(n);
  for (int i = 0; i < n; ++i) {
    d[i] = 3.0 + u(rng);
    a(i, i) = d[i];
    if (i + 1 < n) {
      e[i] = u(rng);
      a(i, i + 1) = a(i + 1, i) = e[i];
    }
    b[i] = r(i) = u(rng);
  }
  ASSERT_TRUE(af::detail::tridiag_solve(d, e, b));
  const Eigen::VectorXd ref = a.partialPivLu().solve(r);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(b[i], ref(i), 1e-14 * ref.lpNorm<Eigen::Infinity>());
}

TEST(TridiagSolveTest, RejectsZeroPivot) {
  std::vector<double> d{1.0, 1.0}, e{1.0, 0.0}, b{1.0, 2.0};  // expected: second pivot 1 - 1 = 0
  EXPECT_FALSE(af::detail::tridiag_solve(d, e, b));
}

}  // namespace
