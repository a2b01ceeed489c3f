#pragma once
/// @file study/stats.hpp
/// @brief Small-sample statistics for the study runner that compares estimation methods over
///        paired cases: a sample summary, the Student-t distribution (through the regularised
///        incomplete beta function), and two-sided paired tests — Student's paired t and
///        Wilcoxon's signed rank (exact null distribution for small untied samples, the normal
///        approximation otherwise). No external statistics library: the formulas are cited where
///        they are implemented (src/core/study/stats.cpp).

#include <limits>
#include <vector>

namespace cardiobo {

/// @brief Count, mean, sample standard deviation (divisor n − 1) and median of a sample.
struct SampleSummary {
  long count = 0;
  double mean = std::numeric_limits<double>::quiet_NaN();    ///< NaN when count = 0
  double sd = std::numeric_limits<double>::quiet_NaN();      ///< sample sd (n − 1); NaN when count < 2
  double median = std::numeric_limits<double>::quiet_NaN();  ///< middle value, or the mean of the
                                                              ///< two middle ones; NaN when count = 0
};

/// @brief Summary of @p values; an empty sample gives count 0 and NaNs. Throws InputError on a
///        NaN value (it has no place in an ordering, so the median would be meaningless).
SampleSummary summarise_sample(const std::vector<double>& values);

/// @brief The regularised incomplete beta function I_x(a, b) = B(x; a, b) / B(a, b) for a, b > 0:
///        0 for x ≤ 0, 1 for x ≥ 1, NaN for a or b ≤ 0 or any NaN argument.
double regularised_incomplete_beta(double a, double b, double x);

/// @brief P(T ≤ @p t) for T Student-t distributed with @p degrees_of_freedom > 0 (need not be an
///        integer; +∞ gives the standard normal). NaN for ν ≤ 0 or a NaN argument.
double student_t_cdf(double t, double degrees_of_freedom);

/// @brief Outcome of a two-sided paired test.
struct PairedTest {
  long pairs = 0;  ///< pairs the test used (Wilcoxon: those with a non-zero difference)
  double statistic = std::numeric_limits<double>::quiet_NaN();  ///< t (paired t test) or W+ (signed rank)
  double p_value = std::numeric_limits<double>::quiet_NaN();    ///< two-sided; NaN when undefined
};

/// @brief Student's paired t test on d = a − b: t = mean(d) / (sd(d)/√n), n − 1 degrees of
///        freedom. When all differences are equal (sd 0) the p-value is 1 if they are 0 (t = 0),
///        else 0 (t = ±∞). Fewer than 2 pairs: t and p NaN. Throws InputError when the lengths
///        differ or a value is NaN.
PairedTest paired_t_test(const std::vector<double>& a, const std::vector<double>& b);

/// @brief Wilcoxon's signed-rank test on d = a − b: zero differences are dropped, ties of |d|
///        (exact equality) get average ranks, the statistic is W+ (the rank sum of positive
///        differences). The p-value is exact for n ≤ 25 untied non-zero differences, else from the
///        normal approximation with tie-corrected variance and a continuity correction of 0.5.
///        No non-zero differences: W+ = 0, p = 1. Throws InputError when the lengths differ or a
///        value is NaN.
PairedTest wilcoxon_signed_rank(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace cardiobo
