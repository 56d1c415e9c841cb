// The rod's banded SPD solver (src/sim/band_solver.hpp) against Eigen's dense Cholesky, for the
// rod's half-bandwidth 8 and another one.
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

template <int KD>
void expect_matches_dense(int n, unsigned seed) {
  const Problem p = make_problem(n, KD, seed);
  std::vector<double> band = p.band;
  const af::detail::BandView v{band.data(), n, KD};
  ASSERT_TRUE(af::detail::band_ldlt<KD>(v));
  Eigen::VectorXd x = p.rhs;
  af::detail::band_ldlt_solve<KD>(v, x.data());
  const Eigen::VectorXd ref = p.dense.llt().solve(p.rhs);
  // expected: the dense solution; tolerance: a few ulps times the condition (about 3 here)
  EXPECT_LE((x - ref).lpNorm<Eigen::Infinity>(), 1e-13 * ref.lpNorm<Eigen::Infinity>());
  // and the residual of the original system
  EXPECT_LE((p.dense * x - p.rhs).lpNorm<Eigen::Infinity>(),
            1e-13 * p.rhs.lpNorm<Eigen::Infinity>());
}

TEST_P(BandSolver, MatchesDenseSolve) { expect_matches_dense<8>(GetParam(), 7u + GetParam()); }

TEST_P(BandSolver, OtherBandwidthMatchesDenseSolve) {
  expect_matches_dense<3>(GetParam(), 13u + GetParam());
}

INSTANTIATE_TEST_SUITE_P(Sizes, BandSolver, ::testing::Values(1, 5, 8, 9, 30, 600));

TEST(BandSolverTest, RejectsMatrixThatIsNotPositiveDefinite) {
  Problem p = make_problem(40, 8, 3u);
  const af::detail::BandView v{p.band.data(), 40, 8};
  v.at(20, 20) = -1.0;  // expected: a non-positive pivot at row 20 at the latest
  EXPECT_FALSE(af::detail::band_ldlt<8>(v));
}

TEST(BandSolverTest, SameInputSameBits) {
  // the step must be bit-for-bit repeatable: two solves of one system agree exactly
  const Problem p = make_problem(300, 8, 21u);
  std::vector<double> b1 = p.band, b2 = p.band;
  Eigen::VectorXd x1 = p.rhs, x2 = p.rhs;
  ASSERT_TRUE(af::detail::band_ldlt<8>(af::detail::BandView{b1.data(), 300, 8}));
  ASSERT_TRUE(af::detail::band_ldlt<8>(af::detail::BandView{b2.data(), 300, 8}));
  af::detail::band_ldlt_solve<8>(af::detail::BandView{b1.data(), 300, 8}, x1.data());
  af::detail::band_ldlt_solve<8>(af::detail::BandView{b2.data(), 300, 8}, x2.data());
  EXPECT_EQ(0, std::memcmp(x1.data(), x2.data(), 300 * sizeof(double)));
}

}  // namespace
