// Tests of include/cardiobo/study/stats.hpp, each against a reference computed without the code under
// test: the Student-t CDF against Simpson integration of its density and the closed forms of
// ν = 1 and ν = 2; I_x(a, b) against its elementary special cases; the paired t test against
// hand arithmetic; the exact signed-rank p against enumeration of all 2^n sign assignments and
// the normal approximation against a hand-computed z; summaries against hand values.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/study/stats.hpp"

namespace cardiobo {
namespace {

const double kPi = 3.14159265358979323846;

double t_density(double x, double nu) {
  const double log_norm = std::lgamma(0.5 * (nu + 1.0)) - std::lgamma(0.5 * nu) - 0.5 * std::log(nu * kPi);
  return std::exp(log_norm - 0.5 * (nu + 1.0) * std::log1p(x * x / nu));
}

/// 0.5 + ∫_0^t f_ν, composite Simpson on 20 000 intervals (the density is symmetric about 0).
double t_cdf_by_simpson(double t, double nu) {
  const int intervals = 20000;
  const double h = t / intervals;
  double sum = t_density(0.0, nu) + t_density(t, nu);
  for (int i = 1; i < intervals; ++i) sum += (i % 2 == 1 ? 4.0 : 2.0) * t_density(i * h, nu);
  return 0.5 + sum * h / 3.0;
}

TEST(Stats, TCdfMatchesNumericalIntegrationOfTheDensity) {
  const double cases[][2] = {{0.5, 3.0},   {1.7, 5.0}, {-2.3, 10.0}, {3.1, 30.0}, {-0.8, 1.5},
                             {2.0, 4.5},   {6.0, 3.0}, {-4.0, 2.5},  {1.0, 200.0}, {0.05, 7.0}};
  for (const auto& c : cases)
    EXPECT_NEAR(student_t_cdf(c[0], c[1]), t_cdf_by_simpson(c[0], c[1]), 1e-10) << "t = " << c[0] << ", ν = " << c[1];
}

TEST(Stats, TCdfMatchesTheClosedFormsForOneAndTwoDegreesOfFreedom) {
  for (double t : {-1000.0, -3.0, -0.2, 0.0, 0.7, 12.0, 250.0}) {
    const double cauchy = 0.5 + std::atan(t) / kPi;
    const double nu2 = 0.5 + t / (2.0 * std::sqrt(2.0 + t * t));
    EXPECT_NEAR(student_t_cdf(t, 1.0), cauchy, 1e-13 + 1e-12 * cauchy) << "t = " << t;
    EXPECT_NEAR(student_t_cdf(t, 2.0), nu2, 1e-13 + 1e-12 * nu2) << "t = " << t;
  }
}

TEST(Stats, TCdfApproachesTheNormalForLargeDegreesOfFreedom) {
  for (double t : {-2.5, -0.3, 1.1, 3.0})
    EXPECT_NEAR(student_t_cdf(t, 1e6), 0.5 * std::erfc(-t / std::sqrt(2.0)), 1e-5) << "t = " << t;
}

TEST(Stats, TCdfIsNanForInvalidDegreesOfFreedomAndSaturatesAtInfiniteT) {
  EXPECT_TRUE(std::isnan(student_t_cdf(1.0, 0.0)));
  EXPECT_TRUE(std::isnan(student_t_cdf(1.0, -2.0)));
  EXPECT_TRUE(std::isnan(student_t_cdf(std::nan(""), 3.0)));
  EXPECT_EQ(student_t_cdf(std::numeric_limits<double>::infinity(), 3.0), 1.0);
  EXPECT_EQ(student_t_cdf(-std::numeric_limits<double>::infinity(), 3.0), 0.0);
}

TEST(Stats, IncompleteBetaMatchesItsElementarySpecialCases) {
  for (double x : {1e-6, 0.05, 0.3, 0.5, 0.77, 0.999}) {
    EXPECT_NEAR(regularised_incomplete_beta(1.0, 1.0, x), x, 1e-14) << "x = " << x;
    for (double a : {0.5, 2.0, 7.3})
      EXPECT_NEAR(regularised_incomplete_beta(a, 1.0, x), std::pow(x, a), 1e-13) << "a = " << a << ", x = " << x;
    for (double b : {0.5, 3.0, 11.0})  // I_x(1, b) = 1 − (1 − x)^b
      EXPECT_NEAR(regularised_incomplete_beta(1.0, b, x), 1.0 - std::pow(1.0 - x, b), 1e-13) << "b = " << b;
  }
  for (double a : {0.5, 3.0, 40.0}) EXPECT_NEAR(regularised_incomplete_beta(a, a, 0.5), 0.5, 1e-13) << "a = " << a;
}

/// I_x(a, b) for integer a, b: P(at least a successes in a + b − 1 Bernoulli(x) trials).
double incomplete_beta_by_binomial_sum(int a, int b, double x) {
  const int n = a + b - 1;
  double sum = 0.0;
  for (int j = a; j <= n; ++j) {
    const double log_choose = std::lgamma(n + 1.0) - std::lgamma(j + 1.0) - std::lgamma(n - j + 1.0);
    sum += std::exp(log_choose + j * std::log(x) + (n - j) * std::log1p(-x));
  }
  return sum;
}

TEST(Stats, IncompleteBetaMatchesTheBinomialSumForIntegerParameters) {
  const int params[][2] = {{3, 7}, {12, 4}, {20, 25}, {2, 2}};
  for (const auto& p : params)
    for (double x : {0.1, 0.35, 0.5, 0.62, 0.9})  // on both sides of (a + 1)/(a + b + 2)
      EXPECT_NEAR(regularised_incomplete_beta(p[0], p[1], x), incomplete_beta_by_binomial_sum(p[0], p[1], x), 1e-13)
          << "a = " << p[0] << ", b = " << p[1] << ", x = " << x;
}

TEST(Stats, IncompleteBetaIsSymmetricUnderSwappingTheParametersAndComplementingX) {
  const double cases[][3] = {{2.0, 5.0, 0.2}, {2.0, 5.0, 0.6}, {0.5, 0.5, 0.9}, {30.0, 4.0, 0.85}, {1.5, 80.0, 0.01}};
  for (const auto& c : cases) {
    const double complement = 1.0 - regularised_incomplete_beta(c[1], c[0], 1.0 - c[2]);
    EXPECT_NEAR(regularised_incomplete_beta(c[0], c[1], c[2]), complement, 1e-13)
        << "a = " << c[0] << ", b = " << c[1] << ", x = " << c[2];
  }
}

TEST(Stats, IncompleteBetaClampsOutsideTheUnitIntervalAndRefusesNonPositiveParameters) {
  EXPECT_EQ(regularised_incomplete_beta(2.0, 3.0, 0.0), 0.0);
  EXPECT_EQ(regularised_incomplete_beta(2.0, 3.0, -1.0), 0.0);
  EXPECT_EQ(regularised_incomplete_beta(2.0, 3.0, 1.0), 1.0);
  EXPECT_TRUE(std::isnan(regularised_incomplete_beta(0.0, 3.0, 0.5)));
  EXPECT_TRUE(std::isnan(regularised_incomplete_beta(2.0, -1.0, 0.5)));
}

TEST(Stats, PairedTTestMatchesAHandComputedExample) {
  // d = a − b = {1, 2, 4}; mean 7/3; deviations −4/3, −1/3, 5/3, squares sum 42/9 = 14/3;
  // sd² = (14/3)/2 = 7/3; se = √(7/3)/√3 = √7/3; t = (7/3)/(√7/3) = √7 ≈ 2.6458, ν = 2.
  // ν = 2: F(t) = 1/2 + t/(2√(2 + t²)), so p = 2(1 − F(|t|)) = 1 − |t|/√(2 + t²) = 1 − √7/3 ≈ 0.11808.
  const PairedTest r = paired_t_test({5.0, 7.0, 9.0}, {4.0, 5.0, 5.0});
  EXPECT_EQ(r.pairs, 3);
  EXPECT_NEAR(r.statistic, std::sqrt(7.0), 1e-14);
  EXPECT_NEAR(r.p_value, 1.0 - std::sqrt(7.0) / 3.0, 1e-14);
  const PairedTest swapped = paired_t_test({4.0, 5.0, 5.0}, {5.0, 7.0, 9.0});
  EXPECT_NEAR(swapped.statistic, -std::sqrt(7.0), 1e-14);
  EXPECT_NEAR(swapped.p_value, 1.0 - std::sqrt(7.0) / 3.0, 1e-14);
}

TEST(Stats, PairedTTestHandlesEqualDifferencesAndTooFewPairs) {
  const PairedTest none = paired_t_test({1.0, 2.0, 3.0}, {1.0, 2.0, 3.0});
  EXPECT_EQ(none.p_value, 1.0);
  EXPECT_EQ(none.statistic, 0.0);
  // Seven differences of exactly 0.1: their mean need not round back to 0.1, yet the test must
  // see equal differences, not a spurious sd of a few ulps.
  const PairedTest up = paired_t_test(std::vector<double>(7, 0.1), std::vector<double>(7, 0.0));
  EXPECT_EQ(up.p_value, 0.0);
  EXPECT_EQ(up.statistic, std::numeric_limits<double>::infinity());
  const PairedTest down = paired_t_test({0.0, 0.0}, {0.5, 0.5});
  EXPECT_EQ(down.p_value, 0.0);
  EXPECT_EQ(down.statistic, -std::numeric_limits<double>::infinity());
  const PairedTest one = paired_t_test({1.0}, {0.0});
  EXPECT_EQ(one.pairs, 1);
  EXPECT_TRUE(std::isnan(one.p_value));
  EXPECT_TRUE(std::isnan(paired_t_test({}, {}).p_value));
}

/// Two-sided exact p of W+ = w for ranks 1…n: every one of the 2^n sign assignments equally likely.
double brute_force_signed_rank_p(int n, double w) {
  long at_most = 0, at_least = 0;
  for (long mask = 0; mask < (1L << n); ++mask) {
    double sum = 0.0;
    for (int r = 1; r <= n; ++r)
      if (mask & (1L << (r - 1))) sum += r;
    at_most += sum <= w;
    at_least += sum >= w;
  }
  return std::min(1.0, 2.0 * std::min(at_most, at_least) / static_cast<double>(1L << n));
}

// d = {0.5, −1.25, 2, 3.5, −0.75, 4.25, 1.5, 2.75}: ranks of |d| are 1, 3, 5, 7, 2, 8, 4, 6, so
// W− = 3 + 2 = 5 and W+ = 36 − 5 = 31; 10 subsets of {1…8} sum to ≤ 5, so p = 2·10/256.
const std::vector<double> kUntiedB = {10.0, 20.0, 5.0, 8.0, 12.0, 3.0, 7.0, 9.0};
const std::vector<double> kUntiedA = {10.5, 18.75, 7.0, 11.5, 11.25, 7.25, 8.5, 11.75};

TEST(Stats, SignedRankExactPMatchesEnumerationOfAllSignAssignments) {
  const PairedTest r = wilcoxon_signed_rank(kUntiedA, kUntiedB);
  EXPECT_EQ(r.pairs, 8);
  EXPECT_EQ(r.statistic, 31.0);
  EXPECT_NEAR(r.p_value, brute_force_signed_rank_p(8, 31.0), 1e-15);
  EXPECT_NEAR(r.p_value, 20.0 / 256.0, 1e-15);
  // d = {1, −2, 3, −4, 5, −6, 7, 8}: W+ = 1 + 3 + 5 + 7 + 8 = 24, near the centre 18.
  const PairedTest centre =
      wilcoxon_signed_rank({1.0, -2.0, 3.0, -4.0, 5.0, -6.0, 7.0, 8.0}, std::vector<double>(8, 0.0));
  EXPECT_EQ(centre.statistic, 24.0);
  EXPECT_NEAR(centre.p_value, brute_force_signed_rank_p(8, 24.0), 1e-15);
}

TEST(Stats, SignedRankNormalApproximationWithTiesMatchesAHandComputedZ) {
  // 30 differences: |d| = 1 ×4 (ranks 1–4, average 2.5), 2 ×6 (5–10, 7.5), 3 ×5 (11–15, 13),
  // 4 ×3 (16–18, 17), 5 ×12 (19–30, 24.5). Negative: all four 1s, three 2s, two 5s, so
  // W− = 4·2.5 + 3·7.5 + 2·24.5 = 81.5 and W+ = 465 − 81.5 = 383.5. E W+ = 30·31/4 = 232.5.
  // Σ(t³ − t) = 60 + 210 + 120 + 24 + 1716 = 2130; σ² = 30·31·61/24 − 2130/48 = 2363.75 − 44.375
  // = 2319.375; z = (383.5 − 232.5 − 0.5)/√2319.375 = 150.5/48.15989 ≈ 3.12501; p = erfc(z/√2) ≈ 0.0017780.
  const std::vector<double> d = {5, -1, 2, 3, -2, 5, 4, 5, -5, 3, 2, -1, 5, 5, 4,
                                 -2, 3, 5, 5, -1, 2, 3, 5, -5, 4, 5, 3, -1, 5, -2};
  std::vector<double> a(d.size()), b(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) {
    b[i] = 100.0 + static_cast<double>(i);
    a[i] = b[i] + d[i];
  }
  const PairedTest r = wilcoxon_signed_rank(a, b);
  EXPECT_EQ(r.pairs, 30);
  EXPECT_EQ(r.statistic, 383.5);
  const double z = 150.5 / std::sqrt(2319.375);
  EXPECT_NEAR(r.p_value, std::erfc(z / std::sqrt(2.0)), 1e-15);
  EXPECT_NEAR(r.p_value, 0.0017780074, 1e-9);
}

TEST(Stats, SignedRankDropsZeroDifferences) {
  std::vector<double> a = kUntiedA, b = kUntiedB;
  for (double v : {4.0, -3.0, 0.25}) {  // three ties a = b, placed among the others
    a.insert(a.begin() + 2, v);
    b.insert(b.begin() + 2, v);
  }
  const PairedTest r = wilcoxon_signed_rank(a, b);
  EXPECT_EQ(r.pairs, 8);
  EXPECT_EQ(r.statistic, 31.0);  // 31 + 6·3 = 49 had the zeros taken ranks 1–3 (Pratt)
  EXPECT_NEAR(r.p_value, 20.0 / 256.0, 1e-15);
  const PairedTest none = wilcoxon_signed_rank({1.0, 2.0}, {1.0, 2.0});
  EXPECT_EQ(none.pairs, 0);
  EXPECT_EQ(none.statistic, 0.0);
  EXPECT_EQ(none.p_value, 1.0);
}

TEST(Stats, SignedRankPIsSymmetricUnderSwappingTheSamples) {
  const PairedTest forward = wilcoxon_signed_rank(kUntiedA, kUntiedB);
  const PairedTest backward = wilcoxon_signed_rank(kUntiedB, kUntiedA);
  EXPECT_EQ(backward.statistic, 36.0 - forward.statistic);
  EXPECT_DOUBLE_EQ(backward.p_value, forward.p_value);
  std::vector<double> a, b;  // 30 tied pairs: the normal-approximation path
  for (int i = 0; i < 30; ++i) {
    a.push_back(i % 7);
    b.push_back((i * 3) % 5);
  }
  const PairedTest f2 = wilcoxon_signed_rank(a, b), b2 = wilcoxon_signed_rank(b, a);
  EXPECT_EQ(f2.pairs, b2.pairs);
  EXPECT_EQ(b2.statistic, f2.pairs * (f2.pairs + 1) / 2.0 - f2.statistic);
  EXPECT_DOUBLE_EQ(b2.p_value, f2.p_value);
}

TEST(Stats, SummaryMatchesHandValuesForOddAndEvenCounts) {
  // {4, 1, 3}: mean 8/3, squared deviations 16/9 + 25/9 + 1/9 = 42/9, sd² = 21/9 = 7/3, median 3.
  const SampleSummary odd = summarise_sample({4.0, 1.0, 3.0});
  EXPECT_EQ(odd.count, 3);
  EXPECT_NEAR(odd.mean, 8.0 / 3.0, 1e-15);
  EXPECT_NEAR(odd.sd, std::sqrt(7.0 / 3.0), 1e-15);
  EXPECT_EQ(odd.median, 3.0);
  // {4, 1, 3, 10}: mean 4.5, squared deviations 0.25 + 12.25 + 2.25 + 30.25 = 45, sd² = 15, median 3.5.
  const SampleSummary even = summarise_sample({4.0, 1.0, 3.0, 10.0});
  EXPECT_EQ(even.count, 4);
  EXPECT_EQ(even.mean, 4.5);
  EXPECT_NEAR(even.sd, std::sqrt(15.0), 1e-15);
  EXPECT_EQ(even.median, 3.5);
  const SampleSummary single = summarise_sample({2.5});
  EXPECT_EQ(single.count, 1);
  EXPECT_EQ(single.mean, 2.5);
  EXPECT_TRUE(std::isnan(single.sd));
  EXPECT_EQ(single.median, 2.5);
  const SampleSummary empty = summarise_sample({});
  EXPECT_EQ(empty.count, 0);
  EXPECT_TRUE(std::isnan(empty.mean) && std::isnan(empty.sd) && std::isnan(empty.median));
}

TEST(Stats, MismatchedLengthsThrowInputErrorNamingBothLengths) {
  const std::vector<double> three = {1.0, 2.0, 3.0}, five = {1.0, 2.0, 3.0, 4.0, 5.0};
  EXPECT_THROW(paired_t_test(three, five), InputError);
  try {
    wilcoxon_signed_rank(three, five);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find('3'), std::string::npos) << message;
    EXPECT_NE(message.find('5'), std::string::npos) << message;
  }
}

TEST(Stats, NanValuesThrowInputError) {
  const double nan = std::nan("");
  EXPECT_THROW(summarise_sample({1.0, nan}), InputError);
  EXPECT_THROW(paired_t_test({1.0, nan}, {0.0, 0.0}), InputError);
  EXPECT_THROW(wilcoxon_signed_rank({1.0, 2.0}, {nan, 0.0}), InputError);
}

}  // namespace
}  // namespace cardiobo
