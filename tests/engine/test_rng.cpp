// Rng: the same seed gives the same stream, uniforms cover [0, 1), and normal() is N(0, 1):
// moments, tail probabilities (including the ziggurat's tail beyond R = 3.654), the whole
// distribution (Kolmogorov–Smirnov) and no lag-1 correlation. Tolerances are 5 standard
// errors of each statistic for the sample size (a correct generator fails one check with
// probability ≈ 6e-7; every check is deterministic for the fixed seed).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <vector>

#include "engine/rng.hpp"

namespace phui {
namespace {

TEST(Rng, SameSeedSameStreamOtherSeedOtherStream) {
  Rng a(42), b(42);
  for (int i = 0; i < 1000; ++i) {
    EXPECT_EQ(a.next_u64(), b.next_u64());
    EXPECT_EQ(a.normal(), b.normal());
  }
  Rng d(42), e(43);
  int same = 0;
  for (int i = 0; i < 1000; ++i) same += d.normal() == e.normal();
  EXPECT_EQ(same, 0);
}

TEST(Rng, ACopyContinuesTheSameStream) {
  // an Rng is a value: a copy continues from the same state (it holds a pointer to the
  // shared ziggurat table, not a copy of it)
  Rng a(9);
  for (int i = 0; i < 100; ++i) a.normal();
  Rng b = a;
  for (int i = 0; i < 10000; ++i) ASSERT_EQ(a.normal(), b.normal());
}

TEST(Rng, FillNormalGivesTheDrawsOfNormalInOrder) {
  // batches of 12 normals (the IMU draws batches of 6): the same stream as 12 normal() calls, bit
  // for bit, also where a draw falls outside its layer's core (1.2 % of 48 000 draws: the
  // wedge and the tail, which consume extra draws)
  Rng a(21), b(21);
  int beyond_3 = 0;
  double batch[12];
  for (int k = 0; k < 4000; ++k) {
    b.fill_normal(batch, 12);
    for (int j = 0; j < 12; ++j) {
      const double x = a.normal();
      ASSERT_EQ(std::bit_cast<uint64_t>(x), std::bit_cast<uint64_t>(batch[j])) << k << " " << j;
      beyond_3 += std::abs(x) > 3.0;
    }
  }
  EXPECT_GT(beyond_3, 0);  // ≈ 130 expected
  EXPECT_EQ(a.next_u64(), b.next_u64());  // the same state afterwards
}

TEST(Rng, UniformIsInTheUnitIntervalWithTheRightMeanAndVariance) {
  Rng r(7);
  const int n = 1'000'000;
  double sum = 0.0, sum2 = 0.0, lo = 1.0, hi = 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    sum += u;
    sum2 += u * u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(var, 1.0 / 12.0, 5.0 * std::sqrt(1.0 / 180.0 / n));  // Var(s²) = 1/180n for U(0,1)
}

TEST(Rng, NormalHasTheMomentsOfAStandardNormal) {
  Rng r(1);
  const int n = 2'000'000;
  double m1 = 0, m2 = 0, m3 = 0, m4 = 0;
  int negative = 0;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    ASSERT_TRUE(std::isfinite(x));
    m1 += x;
    m2 += x * x;
    m3 += x * x * x;
    m4 += x * x * x * x;
    negative += x < 0.0;
  }
  m1 /= n, m2 /= n, m3 /= n, m4 /= n;
  EXPECT_NEAR(m1, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(m2, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(m3, 0.0, 5.0 * std::sqrt(15.0 / n));       // Var(x³) = 15
  EXPECT_NEAR(m4, 3.0, 5.0 * std::sqrt(96.0 / n));       // Var(x⁴) = 105 − 9
  EXPECT_NEAR(static_cast<double>(negative) / n, 0.5, 5.0 * 0.5 / std::sqrt(n));
}

TEST(Rng, NormalTailProbabilitiesMatchErfc) {
  Rng r(2);
  const int n = 4'000'000;
  const double k[] = {1.0, 2.0, 3.0, 3.654, 4.0, 4.5};
  int beyond[6] = {};
  for (int i = 0; i < n; ++i) {
    const double a = std::abs(r.normal());
    for (int j = 0; j < 6; ++j) beyond[j] += a > k[j];
  }
  for (int j = 0; j < 6; ++j) {
    const double p = std::erfc(k[j] / std::sqrt(2.0));  // P(|x| > k)
    const double sigma = std::sqrt(p * (1.0 - p) / n);
    EXPECT_NEAR(static_cast<double>(beyond[j]) / n, p, 5.0 * sigma) << "P(|x| > " << k[j] << ")";
  }
  EXPECT_GT(beyond[5], 0);  // the tail sampler really runs (expected ≈ 27 beyond 4.5)
}

TEST(Rng, NormalPassesKolmogorovSmirnov) {
  Rng r(3);
  const int n = 200'000;
  std::vector<double> x(n);
  for (double& v : x) v = r.normal();
  std::sort(x.begin(), x.end());
  double d = 0.0;
  for (int i = 0; i < n; ++i) {
    const double F = 0.5 * std::erfc(-x[static_cast<std::size_t>(i)] / std::sqrt(2.0));
    d = std::max({d, F - static_cast<double>(i) / n, static_cast<double>(i + 1) / n - F});
  }
  EXPECT_LT(d * std::sqrt(static_cast<double>(n)), 1.95);  // KS critical value at α = 0.001
}

TEST(Rng, SuccessiveNormalsAreUncorrelated) {
  Rng r(4);
  const int n = 1'000'000;
  double prev = r.normal(), sxy = 0.0, sx2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    sxy += prev * x;
    sx2 += x * x;
    prev = x;
  }
  EXPECT_NEAR(sxy / sx2, 0.0, 5.0 / std::sqrt(n));
}

}  // namespace
}  // namespace phui
