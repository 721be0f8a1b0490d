// Tests of vcm::sim::Rng: reference values, determinism, stream splitting, and the moments of
// uniform() and normal(). Statistical tolerances are 5 standard errors of the estimator for the
// sample size used (a correct generator fails one of them with probability ~1e-6; the seeds are
// fixed, so the tests are deterministic anyway).
#include "vcm/sim/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

namespace vcm::sim {
namespace {

std::vector<double> normals(Rng rng, int n) {
  std::vector<double> v(n);
  for (double& x : v) x = rng.normal();
  return v;
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double variance(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return s / static_cast<double>(v.size() - 1);
}

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double ma = mean(a), mb = mean(b);
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

TEST(Rng, MatchesReferenceXoshiro256StarStarWithSplitmix64Seeding) {
  // Reference values from an independent (Python) transcription of Vigna's splitmix64.c and
  // xoshiro256starstar.c: state = four splitmix64 outputs from the seed, then next().
  Rng a(0);
  EXPECT_EQ(a.next_u64(), 0x99ec5f36cb75f2b4ULL);
  EXPECT_EQ(a.next_u64(), 0xbf6e1f784956452aULL);
  EXPECT_EQ(a.next_u64(), 0x1a5f849d4933e6e0ULL);
  EXPECT_EQ(a.next_u64(), 0x6aa594f1262d2d2cULL);
  Rng b(12345);
  EXPECT_EQ(b.next_u64(), 0xbe6a36374160d49bULL);
  EXPECT_EQ(b.next_u64(), 0x214aaa0637a688c6ULL);
  EXPECT_EQ(b.next_u64(), 0xf69d16de9954d388ULL);
  EXPECT_EQ(b.next_u64(), 0x0c60048c4e96e033ULL);
}

TEST(Rng, SameSeedGivesSameSequence) {
  Rng a(42), b(42);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(a.next_u64(), b.next_u64()) << i;
    ASSERT_EQ(a.uniform(), b.uniform()) << i;
    ASSERT_EQ(a.normal(), b.normal()) << i;  // exercises the Box-Muller spare as well
  }
  // A copy continues the same sequence, spare included.
  (void)a.normal();
  Rng c = a;
  for (int i = 0; i < 10; ++i) ASSERT_EQ(a.normal(), c.normal());
}

TEST(Rng, DifferentSeedsDiffer) {
  for (uint64_t seed : {0ULL, 1ULL, 2ULL, 3ULL, 1000ULL}) {
    Rng a(seed), b(seed + 1);
    int equal = 0;
    for (int i = 0; i < 100; ++i) equal += a.next_u64() == b.next_u64();
    EXPECT_EQ(equal, 0) << "seeds " << seed << " and " << seed + 1;
  }
}

TEST(Rng, SplitIsDeterministicAndIndependentOfTheParentsPosition) {
  Rng parent(7);
  const Rng s1 = parent.split(1);
  for (int i = 0; i < 50; ++i) (void)parent.next_u64();  // advancing the parent changes nothing
  Rng s1_again = parent.split(1);
  Rng s1_copy = s1;
  for (int i = 0; i < 100; ++i) ASSERT_EQ(s1_copy.next_u64(), s1_again.next_u64());
  // A split of another parent seed is a different stream.
  Rng other = Rng(8).split(1);
  Rng s1b = Rng(7).split(1);
  EXPECT_NE(other.next_u64(), s1b.next_u64());
}

TEST(Rng, SplitStreamsDifferFromEachOtherAndFromTheParent) {
  const Rng parent(3);
  std::set<uint64_t> first;
  Rng p = parent;
  first.insert(p.next_u64());
  for (uint64_t stream = 0; stream < 64; ++stream) {
    Rng s = parent.split(stream);
    first.insert(s.next_u64());
  }
  EXPECT_EQ(first.size(), 65u) << "two streams (or a stream and its parent) start alike";
}

TEST(Rng, SplitStreamsAreUncorrelated) {
  // For independent streams the sample correlation of N pairs has standard error 1/sqrt(N).
  const int n = 100000;
  const double tol = 5.0 / std::sqrt(static_cast<double>(n));
  const Rng parent(11);
  const auto p = normals(parent, n);
  const auto a = normals(parent.split(1), n);
  const auto b = normals(parent.split(2), n);
  EXPECT_LT(std::abs(correlation(a, b)), tol);
  EXPECT_LT(std::abs(correlation(p, a)), tol);
  EXPECT_LT(std::abs(correlation(p, b)), tol);
}

TEST(Rng, UniformIsInUnitIntervalWithTheRightMoments) {
  Rng rng(5);
  const int n = 200000;
  std::vector<double> v(n);
  for (double& x : v) {
    x = rng.uniform();
    ASSERT_GE(x, 0.0);
    ASSERT_LT(x, 1.0);
  }
  // U(0,1): mean 1/2, variance 1/12; se(mean) = sqrt(1/12/N), se(var) = sqrt((1/80 - 1/144)/N).
  EXPECT_NEAR(mean(v), 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(variance(v), 1.0 / 12.0, 5.0 * std::sqrt((1.0 / 80.0 - 1.0 / 144.0) / n));
}

TEST(Rng, NormalHasZeroMeanUnitVarianceAndGaussianShape) {
  const int n = 200000;
  const auto v = normals(Rng(2024), n);
  // se(mean) = 1/sqrt(N); se(sample variance) = sqrt(2/(N-1)) for a normal population.
  EXPECT_NEAR(mean(v), 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(variance(v), 1.0, 5.0 * std::sqrt(2.0 / (n - 1)));
  // Shape: P(|z| < 1) = 0.682689, P(|z| < 2) = 0.954500; se of a fraction sqrt(p(1-p)/N).
  int in1 = 0, in2 = 0;
  for (double x : v) {
    ASSERT_TRUE(std::isfinite(x));
    in1 += std::abs(x) < 1.0;
    in2 += std::abs(x) < 2.0;
  }
  const double p1 = 0.682689, p2 = 0.954500;
  EXPECT_NEAR(in1 / double(n), p1, 5.0 * std::sqrt(p1 * (1 - p1) / n));
  EXPECT_NEAR(in2 / double(n), p2, 5.0 * std::sqrt(p2 * (1 - p2) / n));
  // Consecutive values (the two halves of a Box-Muller pair, and across pairs) are uncorrelated.
  std::vector<double> even, odd, odd_shift, even_next;
  for (int i = 0; i + 2 < n; i += 2) {
    even.push_back(v[i]);
    odd.push_back(v[i + 1]);
    odd_shift.push_back(v[i + 1]);
    even_next.push_back(v[i + 2]);
  }
  const double tol = 5.0 / std::sqrt(static_cast<double>(even.size()));
  EXPECT_LT(std::abs(correlation(even, odd)), tol);
  EXPECT_LT(std::abs(correlation(odd_shift, even_next)), tol);
}

TEST(Rng, NormalWithMeanAndSigmaScales) {
  const int n = 100000;
  Rng rng(9);
  std::vector<double> v(n);
  for (double& x : v) x = rng.normal(3.0, 0.5);
  EXPECT_NEAR(mean(v), 3.0, 5.0 * 0.5 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(variance(v)), 0.5, 5.0 * 0.5 / std::sqrt(2.0 * n));
}

}  // namespace
}  // namespace vcm::sim
