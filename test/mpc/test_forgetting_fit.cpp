// ForgettingFit2: exponentially weighted least squares in two parameters with a prior and one
// parameter clamped (the online fits of TrackModelAdapter and TurnSlipFit).
#include "vcm/mpc/forgetting_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace vcm::mpc {
namespace {

// y = 0.4 + 1.5 x over x sweeping [-1, 1], dt 0.05 s.
void feed(ForgettingFit2* f, double a, double b, int n, double dt = 0.05) {
  for (int i = 0; i < n; ++i) {
    const double x = std::sin(0.1 * i);
    f->add(Eigen::Vector2d(1.0, x), a + b * x, dt);
  }
}

TEST(ForgettingFit2, WithoutSamplesThePriorStands) {
  ForgettingFit2 f(5.0, Eigen::Vector2d(0.2, 0.7), Eigen::Vector2d(1.0, 1.0));
  Eigen::Vector2d th;
  ASSERT_TRUE(f.solve(1, -10.0, 10.0, &th));
  EXPECT_DOUBLE_EQ(th(0), 0.2);
  EXPECT_DOUBLE_EQ(th(1), 0.7);
  EXPECT_EQ(f.information(1), 0.0);
}

TEST(ForgettingFit2, RecoversNoiseFreeParametersAgainstAWeakPrior) {
  ForgettingFit2 f(10.0, Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1e-9, 1e-9));
  feed(&f, 0.4, 1.5, 400);
  Eigen::Vector2d th;
  ASSERT_TRUE(f.solve(1, -10.0, 10.0, &th));
  EXPECT_NEAR(th(0), 0.4, 1e-6);
  EXPECT_NEAR(th(1), 1.5, 1e-6);
  EXPECT_GT(f.information(1), 1.0);
}

TEST(ForgettingFit2, TheRegularisedEstimateSolvesTheNormalEquations) {
  const Eigen::Vector2d prior(1.0, -0.5), w(0.3, 2.0);
  ForgettingFit2 f(3.0, prior, w);
  // The same samples by hand: forgetting lambda = exp(-dt / tau) per sample.
  Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector2d phi(std::cos(0.3 * i), 1.0 + 0.1 * i);
    const double y = 2.0 * phi(0) - phi(1) + 0.01 * (i % 3), dt = 0.1;
    f.add(phi, y, dt);
    const double lam = std::exp(-dt / 3.0);
    a = lam * a + dt * phi * phi.transpose();
    b = lam * b + dt * y * phi;
  }
  Eigen::Vector2d th;
  ASSERT_TRUE(f.solve(0, -100.0, 100.0, &th));
  const Eigen::Matrix2d m = a + Eigen::Matrix2d(w.asDiagonal());
  const Eigen::Vector2d r = m * th - (b + w.cwiseProduct(prior));
  EXPECT_LT(r.norm(), 1e-12 * (1.0 + b.norm()));
  EXPECT_DOUBLE_EQ(f.information(1), a(1, 1));
}

TEST(ForgettingFit2, AtABoundTheOtherParameterIsTheBestForIt) {
  ForgettingFit2 f(10.0, Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1e-3, 1e-3));
  feed(&f, 0.4, 1.5, 400);
  Eigen::Vector2d th;
  ASSERT_TRUE(f.solve(1, 0.0, 1.0, &th));
  EXPECT_DOUBLE_EQ(th(1), 1.0);
  // The cost in theta(0) with theta(1) = 1 is smallest at th(0): a step either way raises it.
  auto cost = [&](double t0) {
    double c = 1e-3 * t0 * t0 + 1e-3 * 1.0;
    const double lam = std::exp(-0.05 / 10.0);
    double wk = 1.0;
    for (int i = 399; i >= 0; --i) {  // newest first: weight lam^(age)
      const double x = std::sin(0.1 * i);
      const double e = 0.4 + 1.5 * x - (t0 + 1.0 * x);
      c += wk * 0.05 * e * e;
      wk *= lam;
    }
    return c;
  };
  EXPECT_LT(cost(th(0)), cost(th(0) + 1e-3));
  EXPECT_LT(cost(th(0)), cost(th(0) - 1e-3));
  // Clamping the other parameter instead.
  ASSERT_TRUE(f.solve(0, -1.0, 0.1, &th));
  EXPECT_DOUBLE_EQ(th(0), 0.1);
  EXPECT_GT(th(1), 1.0);
}

TEST(ForgettingFit2, OldSamplesAreForgotten) {
  ForgettingFit2 f(2.0, Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1e-6, 1e-6));
  feed(&f, 0.0, 3.0, 400);  // 20 s of one ground
  feed(&f, 0.0, 1.0, 400);  // then 20 s (10 tau) of another
  Eigen::Vector2d th;
  ASSERT_TRUE(f.solve(1, -10.0, 10.0, &th));
  EXPECT_NEAR(th(1), 1.0, 1e-3);
  f.reset();
  ASSERT_TRUE(f.solve(1, -10.0, 10.0, &th));
  EXPECT_DOUBLE_EQ(th(1), 0.0);
}

TEST(ForgettingFit2, ANonFiniteFitLeavesTheEstimateUnchanged) {
  ForgettingFit2 f(5.0, Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(1.0, 1.0));
  f.add(Eigen::Vector2d(1.0, std::numeric_limits<double>::infinity()), 1.0, 0.05);
  Eigen::Vector2d th(7.0, 8.0);
  EXPECT_FALSE(f.solve(1, -1.0, 1.0, &th));
  EXPECT_EQ(th, Eigen::Vector2d(7.0, 8.0));
}

TEST(ForgettingFit2, BadArgumentsThrow) {
  const Eigen::Vector2d p(0.0, 0.0), w(1.0, 1.0);
  EXPECT_THROW(ForgettingFit2(0.0, p, w), std::invalid_argument);
  EXPECT_THROW(ForgettingFit2(std::nan(""), p, w), std::invalid_argument);
  EXPECT_THROW(ForgettingFit2(1.0, p, Eigen::Vector2d(1.0, 0.0)), std::invalid_argument);
  EXPECT_THROW(ForgettingFit2(1.0, Eigen::Vector2d(std::nan(""), 0.0), w), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::mpc
