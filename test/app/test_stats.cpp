#include "vcm/app/stats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "vcm/sim/random.hpp"

namespace vcm::app {
namespace {

TEST(Stats, BootstrapOfAConstantIsThatConstant) {
  const Interval ci = bootstrap_mean_ci(std::vector<double>(20, 3.5));
  EXPECT_DOUBLE_EQ(ci.lo, 3.5);
  EXPECT_DOUBLE_EQ(ci.hi, 3.5);
}

TEST(Stats, BootstrapIntervalMatchesTheNormalTheory) {
  // 400 draws of N(2, 1): the 95 % interval of the mean is about 2 +- 1.96/sqrt(400) = +-0.098.
  sim::Rng rng(7);
  std::vector<double> v(400);
  double mean = 0.0;
  for (double& x : v) {
    x = rng.normal(2.0, 1.0);
    mean += x / 400.0;
  }
  const Interval ci = bootstrap_mean_ci(v);
  EXPECT_LT(ci.lo, mean);
  EXPECT_GT(ci.hi, mean);
  const double half = 0.5 * (ci.hi - ci.lo);
  EXPECT_NEAR(half, 1.96 / 20.0, 0.015);  // the sample sd differs from 1 by a few percent
  EXPECT_NEAR(0.5 * (ci.hi + ci.lo), mean, 0.01);
  // A wider level gives a wider interval; the same seed gives the same interval.
  const Interval ci99 = bootstrap_mean_ci(v, 0.99);
  EXPECT_LT(ci99.lo, ci.lo);
  EXPECT_GT(ci99.hi, ci.hi);
  const Interval again = bootstrap_mean_ci(v);
  EXPECT_EQ(again.lo, ci.lo);
  EXPECT_EQ(again.hi, ci.hi);
}

TEST(Stats, BootstrapRefusesBadArguments) {
  EXPECT_THROW(bootstrap_mean_ci({}), std::invalid_argument);
  EXPECT_THROW(bootstrap_mean_ci({1.0}, 1.5), std::invalid_argument);
  EXPECT_THROW(bootstrap_mean_ci({1.0}, 0.95, 10), std::invalid_argument);
}

TEST(Stats, PairedComparisonWinRateAndMeans) {
  // Lower is better: b wins on pairs 0 (0 < 1) and 3 (3 < 4), ties on pair 1, loses on pair 2.
  const PairedComparison c = compare_paired({1, 2, 3, 4}, {0, 2, 5, 3}, Better::kLower);
  EXPECT_EQ(c.n, 4u);
  EXPECT_DOUBLE_EQ(c.mean_a, 2.5);
  EXPECT_DOUBLE_EQ(c.mean_b, 2.5);
  EXPECT_DOUBLE_EQ(c.mean_diff, 0.0);
  EXPECT_DOUBLE_EQ(c.win_rate, 0.5);
  EXPECT_DOUBLE_EQ(c.tie_rate, 0.25);
  EXPECT_LE(c.ci.lo, 0.0);
  EXPECT_GE(c.ci.hi, 0.0);
  // Higher is better: the loss on pair 2 becomes the only win.
  const PairedComparison h = compare_paired({1, 2, 3, 4}, {0, 2, 5, 3}, Better::kHigher);
  EXPECT_DOUBLE_EQ(h.win_rate, 0.25);
}

TEST(Stats, ClearImprovementHasAnIntervalBelowZero) {
  std::vector<double> a, b;
  for (int i = 0; i < 15; ++i) {
    a.push_back(1.0 + 0.1 * (i % 5));
    b.push_back(0.7 + 0.1 * (i % 5) + 0.01 * (i % 3));
  }
  const PairedComparison c = compare_paired(a, b, Better::kLower);
  EXPECT_LT(c.ci.hi, 0.0);
  EXPECT_NEAR(c.mean_diff, -0.29, 1e-12);  // -0.3 + mean of 0.01*(i%3) = -0.3 + 0.01
  EXPECT_DOUBLE_EQ(c.win_rate, 1.0);
}

TEST(Stats, PairedComparisonRefusesMismatchedInput) {
  EXPECT_THROW(compare_paired({1, 2}, {1}, Better::kLower), std::invalid_argument);
  EXPECT_THROW(compare_paired({}, {}, Better::kLower), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::app
