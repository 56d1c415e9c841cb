#include "angioforce/runtime/telemetry.hpp"

#include <gtest/gtest.h>

using namespace af;

TEST(TimeHistogram, QuantilesOfAUniformSetWithinOneBin) {
  // a quantile is reported as the upper edge of its bin: at most one bin (plus rounding) high
  const double tol = 1.01 * TimeHistogram::kBinWidth;
  TimeHistogram h;
  for (int i = 1; i <= 1000; ++i) h.add(i * 1e-6);  // 1 .. 1000 us
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_NEAR(h.quantile(0.5), 500e-6, tol);
  EXPECT_NEAR(h.quantile(0.99), 990e-6, tol);
  EXPECT_NEAR(h.quantile(0.999), 999e-6, tol);
  EXPECT_DOUBLE_EQ(h.max(), 1000e-6);
}

TEST(TimeHistogram, OverflowCountsAndReportsTheMax) {
  TimeHistogram h;
  h.add(1e-6);
  h.add(0.5);  // beyond the 20 ms range
  EXPECT_DOUBLE_EQ(h.quantile(1.0), 0.5);
  EXPECT_DOUBLE_EQ(h.max(), 0.5);
}

TEST(TimeHistogram, EmptyIsZero) {
  TimeHistogram h;
  EXPECT_EQ(h.quantile(0.5), 0.0);
}
