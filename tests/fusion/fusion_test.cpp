#include "angioforce/fusion/fusion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

namespace af {
namespace {

using Arr = std::array<double, kNumComponents>;
using Used = std::array<bool, kNumComponents>;

TEST(FusionWeights, ClosedFormForFourComponents) {
  // sigma^2 = 1, 2, 4, 8: sum 1/s^2 = 1.875, W = (1, .5, .25, .125) / 1.875,
  // sigma^2_min = 1 / 1.875 = 0.533333
  const FusionWeights w = weights_from_variances({1.0, 2.0, 4.0, 8.0}, {true, true, true, true});
  EXPECT_NEAR(w.w[0], 0.5333333333, 1e-9);
  EXPECT_NEAR(w.w[1], 0.2666666667, 1e-9);
  EXPECT_NEAR(w.w[2], 0.1333333333, 1e-9);
  EXPECT_NEAR(w.w[3], 0.0666666667, 1e-9);
  ASSERT_TRUE(w.sigma2_min.has_value());
  EXPECT_NEAR(*w.sigma2_min, 0.5333333333, 1e-9);
  EXPECT_EQ(w.source, "variances");
}

TEST(FusionWeights, PaperRatioGivesPaperWeights) {
  // variances in ratio 0.144 : 0.856 give weights 0.856 : 0.144 (paper §V), any scale
  for (double scale : {1e-6, 1e-3, 1.0, 42.0}) {
    const FusionWeights w = weights_from_variances({0.144 * scale, 0.856 * scale, 0.0, 0.0},
                                                   {true, true, false, false});
    EXPECT_NEAR(w.w[0], 0.856, 1e-12);
    EXPECT_NEAR(w.w[1], 0.144, 1e-12);
    EXPECT_EQ(w.w[2], 0.0);
    EXPECT_EQ(w.w[3], 0.0);
    // eq. (15): 1 / (1/0.144 + 1/0.856) = 0.144 * 0.856 = 0.123264 (times scale)
    EXPECT_NEAR(*w.sigma2_min / scale, 0.144 * 0.856, 1e-12);
  }
}

TEST(FusionWeights, Sigma2MinEqualsTotalVarianceAtOptimum) {
  const Arr var{0.3, 0.7, 2.0, 5.0};
  const Used used{true, true, true, false};
  const FusionWeights w = weights_from_variances(var, used);
  EXPECT_NEAR(calc_total_variance(w.w, var, used), *w.sigma2_min, 1e-14);
  EXPECT_NEAR(*w.sigma2_min, 1.0 / (1 / 0.3 + 1 / 0.7 + 1 / 2.0), 1e-14);
  EXPECT_EQ(w.w[3], 0.0);
  EXPECT_NEAR(w.w[0] + w.w[1] + w.w[2], 1.0, 1e-15);
}

TEST(FusionWeights, MinimiseTotalVarianceAmongWeightsSummingToOne) {
  // many random perturbations that keep sum W = 1: sigma^2 (eq. 14) never drops below the optimum
  std::mt19937_64 rng(20261212);
  std::uniform_real_distribution<double> var_dist(0.01, 10.0);
  std::normal_distribution<double> step(0.0, 0.05);
  for (int trial = 0; trial < 50; ++trial) {
    const Arr var{var_dist(rng), var_dist(rng), var_dist(rng), var_dist(rng)};
    const Used used{true, true, true, true};
    const FusionWeights opt = weights_from_variances(var, used);
    const double s2_opt = calc_total_variance(opt.w, var, used);
    for (int k = 0; k < 200; ++k) {
      Arr d{step(rng), step(rng), step(rng), step(rng)};
      const double mean = (d[0] + d[1] + d[2] + d[3]) / 4.0;
      Arr w = opt.w;
      for (int i = 0; i < 4; ++i) w[i] += d[i] - mean;  // sum stays 1
      ASSERT_NEAR(w[0] + w[1] + w[2] + w[3], 1.0, 1e-12);
      // the excess is exactly sum d_i^2 sigma_i^2 > 0 (the cross term vanishes at the optimum)
      EXPECT_GT(calc_total_variance(w, var, used), s2_opt);
    }
  }
}

TEST(FusionWeights, BadVariancesThrowNamingTheComponent) {
  const Used two{true, true, false, false};
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    try {
      weights_from_variances({1.0, bad, 1.0, 1.0}, two);
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("friction"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(weights_from_variances({1, 1, 1, 1}, {false, false, false, false}),
               std::invalid_argument);
  // an unused component's variance is ignored, even when NaN
  EXPECT_NO_THROW(weights_from_variances({1.0, 1.0, std::nan(""), -3.0}, two));
}

TEST(FusionWeights, GivenWeightsChecked) {
  const FusionWeights w = weights_given({0.7, 0.3, 0.5, 0.0}, {true, true, false, false});
  EXPECT_DOUBLE_EQ(w.w[0], 0.7);
  EXPECT_DOUBLE_EQ(w.w[1], 0.3);
  EXPECT_EQ(w.w[2], 0.0);  // unused: stored as 0
  EXPECT_FALSE(w.sigma2_min.has_value());
  EXPECT_EQ(w.source, "given");
  EXPECT_THROW(weights_given({0.7, 0.4, 0, 0}, {true, true, false, false}), std::invalid_argument);
  EXPECT_THROW(weights_given({1.2, -0.2, 0, 0}, {true, true, false, false}), std::invalid_argument);
  EXPECT_THROW(weights_given({std::nan(""), 1, 0, 0}, {true, true, false, false}),
               std::invalid_argument);
  EXPECT_THROW(weights_given({1, 0, 0, 0}, {false, false, false, false}), std::invalid_argument);
}

TEST(FusedForce, WeightedSumOfUsedComponents) {
  FusionWeights w;  // paper default 0.856 / 0.144
  // 0.856 * 0.5 + 0.144 * 0.05 = 0.4352 N; unused blood/viscous ignored even when NaN
  EXPECT_NEAR(calc_fused_force(w, {0.5, 0.05, std::nan(""), std::nan("")}), 0.4352, 1e-15);
  EXPECT_EQ(calc_fused_force(w, {std::nan(""), 0.05, 0.0, 0.0}), 0.0);
  const FusionWeights all = weights_given({0.25, 0.25, 0.25, 0.25}, {true, true, true, true});
  EXPECT_NEAR(calc_fused_force(all, {1.0, 2.0, 3.0, 4.0}), 2.5, 1e-15);
}

TEST(FusionComponents, Names) {
  EXPECT_STREQ(component_name(0), "collision");
  EXPECT_STREQ(component_name(1), "friction");
  EXPECT_STREQ(component_name(2), "blood");
  EXPECT_STREQ(component_name(3), "viscous");
  EXPECT_STREQ(component_name(7), "unknown");
}

}  // namespace
}  // namespace af
