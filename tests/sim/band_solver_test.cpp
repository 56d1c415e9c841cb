// The rod's banded SPD solver (src/sim/band_solver.hpp) against Eigen's dense Cholesky, and its
// unrolled kd = 8 path against the general row-by-row one: the step's results must not depend
// on which of the two ran, so they are compared bit for bit.
#include "band_solver.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstring>
#include <random>
#include <vector>

namespace {

// a random SPD band matrix of half-bandwidth kd (diagonally dominant), as dense and as band
struct Problem {
  Eigen::MatrixXd dense;
  std::vector<double> band;
  Eigen::VectorXd rhs;
};

Problem make_problem(int n, int kd, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Problem p;
  p.dense = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = std::max(0, i - kd); j < i; ++j) p.dense(i, j) = p.dense(j, i) = u(rng);
  for (int i = 0; i < n; ++i) p.dense(i, i) = 2.0 * kd + 1.0 + u(rng);
  p.band.assign(static_cast<std::size_t>(n) * (kd + 1), 0.0);
  const af::detail::BandView v{p.band.data(), n, kd};
  for (int i = 0; i < n; ++i)
    for (int j = std::max(0, i - kd); j <= i; ++j) v.at(i, j) = p.dense(i, j);
  p.rhs = Eigen::VectorXd::NullaryExpr(n, [&](Eigen::Index) { return u(rng); });
  return p;
}

// sizes below, at and above the bandwidth (the tail loop and the unrolled one)
class BandSolver : public ::testing::TestWithParam<int> {};

TEST_P(BandSolver, MatchesDenseCholesky) {
  const int n = GetParam();
  const Problem p = make_problem(n, 8, 7u + static_cast<unsigned>(n));
  std::vector<double> band = p.band;
  const af::detail::BandView v{band.data(), n, 8};
  ASSERT_TRUE(af::detail::band_cholesky(v));
  Eigen::VectorXd x = p.rhs;
  af::detail::band_solve(v, x.data());
  const Eigen::VectorXd ref = p.dense.llt().solve(p.rhs);
  // expected: the dense solution; tolerance: a few ulps times the condition (about 3 here)
  EXPECT_LE((x - ref).lpNorm<Eigen::Infinity>(), 1e-13 * ref.lpNorm<Eigen::Infinity>());
  // and the residual of the original system
  EXPECT_LE((p.dense * x - p.rhs).lpNorm<Eigen::Infinity>(),
            1e-13 * p.rhs.lpNorm<Eigen::Infinity>());
}

TEST_P(BandSolver, UnrolledPathIsBitForBitTheGeneralOne) {
  const int n = GetParam();
  const Problem p = make_problem(n, 8, 11u + static_cast<unsigned>(n));
  std::vector<double> fast = p.band, slow = p.band;
  ASSERT_TRUE(af::detail::band_cholesky(af::detail::BandView{fast.data(), n, 8}));
  ASSERT_TRUE(af::detail::band_cholesky_rows(af::detail::BandView{slow.data(), n, 8}));
  EXPECT_EQ(0, std::memcmp(fast.data(), slow.data(), fast.size() * sizeof(double)));
  Eigen::VectorXd xf = p.rhs, xs = p.rhs;
  af::detail::band_solve(af::detail::BandView{fast.data(), n, 8}, xf.data());
  af::detail::band_solve_rows(af::detail::BandView{slow.data(), n, 8}, xs.data());
  EXPECT_EQ(0, std::memcmp(xf.data(), xs.data(), static_cast<std::size_t>(n) * sizeof(double)));
}

INSTANTIATE_TEST_SUITE_P(Sizes, BandSolver, ::testing::Values(1, 5, 8, 9, 30, 600));

TEST(BandSolverTest, RejectsMatrixThatIsNotPositiveDefinite) {
  Problem p = make_problem(40, 8, 3u);
  const af::detail::BandView v{p.band.data(), 40, 8};
  v.at(20, 20) = -1.0;  // expected: a non-positive pivot at row 20 at the latest
  EXPECT_FALSE(af::detail::band_cholesky(v));
}

TEST(BandSolverTest, OtherBandwidthsTakeTheGeneralPath) {
  const Problem p = make_problem(50, 3, 5u);
  std::vector<double> band = p.band;
  const af::detail::BandView v{band.data(), 50, 3};
  ASSERT_TRUE(af::detail::band_cholesky(v));
  Eigen::VectorXd x = p.rhs;
  af::detail::band_solve(v, x.data());
  const Eigen::VectorXd ref = p.dense.llt().solve(p.rhs);
  EXPECT_LE((x - ref).lpNorm<Eigen::Infinity>(), 1e-13 * ref.lpNorm<Eigen::Infinity>());
}

}  // namespace
