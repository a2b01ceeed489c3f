#include "cardiobo/study/stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
/// Below this a Lentz denominator counts as zero and is replaced, so the recurrence survives a
/// vanishing partial convergent instead of dividing by it (Numerical Recipes §5.2).
constexpr double kTiny = 1e-300;
constexpr double kEpsilon = 1e-15;
/// The fraction needs O(√max(a, b)) terms once x is on the convergent side; this bound is far
/// beyond any degrees of freedom a study produces.
constexpr int kMaxTerms = 10000;
/// 2^25 subsets still fit exactly in a double, and the count table has only n(n+1)/2 + 1 entries.
constexpr long kExactMaxPairs = 25;

void refuse_nan(const std::vector<double>& values, const char* context) {
  for (std::size_t i = 0; i < values.size(); ++i)
    if (std::isnan(values[i])) throw InputError(std::string(context) + ": value " + std::to_string(i) + " is NaN");
}

/// d = a − b, after the checks both paired tests owe their caller.
std::vector<double> differences(const std::vector<double>& a, const std::vector<double>& b, const char* context) {
  if (a.size() != b.size())
    throw InputError(std::string(context) + ": samples of different lengths (" + std::to_string(a.size()) + " and " +
                     std::to_string(b.size()) + ")");
  refuse_nan(a, context);
  refuse_nan(b, context);
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return d;
}

/// K = 1 + d1/(1 + d2/(1 + …)), the continued fraction of I_x(a, b) = x^a y^b / (a B(a, b) K)
/// (Abramowitz & Stegun 26.5.8; Numerical Recipes §6.4), by the modified Lentz method:
/// d_{2m} = m(b − m)x / ((a + 2m − 1)(a + 2m)), d_{2m+1} = −(a + m)(a + b + m)x / ((a + 2m)(a + 2m + 1)).
double beta_fraction(double a, double b, double x) {
  double f = 1.0, c = 1.0, d = 0.0;
  for (int j = 1; j <= kMaxTerms; ++j) {
    const int m = j / 2;
    const double dj = (j % 2 == 0) ? m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
                                   : -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1));
    d = 1.0 + dj * d;
    c = 1.0 + dj / c;
    if (std::fabs(d) < kTiny) d = kTiny;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = c * d;
    f *= delta;
    if (std::fabs(delta - 1.0) < kEpsilon) break;
  }
  return f;
}

/// I_x(a, b) with y = 1 − x passed separately: the t distribution has both x and y as exact
/// ratios, and forming 1 − x there would cancel away the digits of small tails.
double incomplete_beta(double a, double b, double x, double y) {
  if (x <= 0.0) return 0.0;
  if (y <= 0.0) return 1.0;
  const double log_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log(y);
  const double front = std::exp(log_front);
  // The fraction converges fast only for x < (a + 1)/(a + b + 2) (about the beta mean); beyond
  // it the symmetry I_x(a, b) = 1 − I_y(b, a) moves the evaluation to the fast side.
  if (x < (a + 1.0) / (a + b + 2.0)) return front / (a * beta_fraction(a, b, x));
  return 1.0 - front / (b * beta_fraction(b, a, y));
}

double mean_of(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); }

/// Two-pass sample sd: subtracting the mean first avoids the cancellation of Σx² − n x̄².
double sd_of(const std::vector<double>& v, double mean) {
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / (v.size() - 1));
}

}  // namespace

SampleSummary summarise_sample(const std::vector<double>& values) {
  refuse_nan(values, "summarise_sample");
  SampleSummary s;
  s.count = static_cast<long>(values.size());
  if (values.empty()) return s;
  s.mean = mean_of(values);
  if (s.count >= 2) s.sd = sd_of(values, s.mean);
  std::vector<double> sorted(values);
  std::sort(sorted.begin(), sorted.end());
  const std::size_t half = sorted.size() / 2;
  s.median = (sorted.size() % 2 == 1) ? sorted[half] : 0.5 * (sorted[half - 1] + sorted[half]);
  return s;
}

double regularised_incomplete_beta(double a, double b, double x) {
  if (std::isnan(a) || std::isnan(b) || std::isnan(x) || a <= 0.0 || b <= 0.0) return kNaN;
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  return incomplete_beta(a, b, x, 1.0 - x);
}

double student_t_cdf(double t, double degrees_of_freedom) {
  const double nu = degrees_of_freedom;
  if (std::isnan(t) || std::isnan(nu) || nu <= 0.0) return kNaN;
  if (std::isinf(nu)) return 0.5 * std::erfc(-t / std::sqrt(2.0));
  if (std::isinf(t)) return t > 0.0 ? 1.0 : 0.0;
  // P(|T| > |t|) = I_x(ν/2, 1/2) with x = ν/(ν + t²) (Numerical Recipes §6.4, A(t|ν));
  // both ratios are written so that neither t² → ∞ nor t → 0 produces ∞/∞.
  const double t2 = t * t;
  const double x = 1.0 / (1.0 + t2 / nu);
  const double y = 1.0 / (1.0 + nu / t2);
  const double tail = 0.5 * incomplete_beta(0.5 * nu, 0.5, x, y);
  return t > 0.0 ? 1.0 - tail : tail;
}

PairedTest paired_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  const std::vector<double> d = differences(a, b, "paired_t_test");
  PairedTest result;
  result.pairs = static_cast<long>(d.size());
  if (d.size() < 2) return result;
  // Checked on the differences themselves, not on sd == 0: the mean of n equal values need not
  // round back to that value, which would leave a spurious sd of a few ulps and a huge t.
  if (std::all_of(d.begin(), d.end(), [&](double x) { return x == d[0]; })) {
    result.statistic = d[0] == 0.0 ? 0.0 : std::copysign(kInf, d[0]);
    result.p_value = d[0] == 0.0 ? 1.0 : 0.0;
    return result;
  }
  const double n = static_cast<double>(d.size());
  const double mean = mean_of(d);
  const double t = mean / (sd_of(d, mean) / std::sqrt(n));
  const double nu = n - 1.0;
  result.statistic = t;
  // Two-sided p = 2(1 − F(|t|)) = I_{ν/(ν+t²)}(ν/2, 1/2), taken directly so small p keep their digits.
  const double t2 = t * t;
  result.p_value = std::isinf(t) ? 0.0 : incomplete_beta(0.5 * nu, 0.5, 1.0 / (1.0 + t2 / nu), 1.0 / (1.0 + nu / t2));
  return result;
}

PairedTest wilcoxon_signed_rank(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d = differences(a, b, "wilcoxon_signed_rank");
  // Wilcoxon's (1945) convention: a zero difference carries no sign, so it is dropped before
  // ranking rather than split between the two sides (Pratt's alternative ranks it and discards it).
  d.erase(std::remove(d.begin(), d.end(), 0.0), d.end());
  const long n = static_cast<long>(d.size());
  PairedTest result;
  result.pairs = n;
  if (n == 0) {
    result.statistic = 0.0;
    result.p_value = 1.0;
    return result;
  }
  std::vector<long> order(n);
  std::iota(order.begin(), order.end(), 0L);
  std::sort(order.begin(), order.end(), [&](long i, long j) { return std::fabs(d[i]) < std::fabs(d[j]); });
  double w_plus = 0.0;
  double tie_sum = 0.0;  // Σ (t³ − t) over groups of tied |d|
  for (long start = 0; start < n;) {
    long end = start + 1;
    while (end < n && std::fabs(d[order[end]]) == std::fabs(d[order[start]])) ++end;
    const double rank = 0.5 * (start + 1 + end);  // mean of the ranks start+1 … end
    for (long k = start; k < end; ++k)
      if (d[order[k]] > 0.0) w_plus += rank;
    const double t = static_cast<double>(end - start);
    tie_sum += t * t * t - t;
    start = end;
  }
  result.statistic = w_plus;
  const double nd = static_cast<double>(n);
  if (n <= kExactMaxPairs && tie_sum == 0.0) {
    // Under H0 each rank is positive with probability 1/2 independently, so the number of ways to
    // reach W+ = s is the number of subsets of {1 … n} summing to s (0/1 knapsack over the ranks).
    const long max_sum = n * (n + 1) / 2;
    std::vector<double> ways(max_sum + 1, 0.0);
    ways[0] = 1.0;
    for (long r = 1; r <= n; ++r)
      for (long s = max_sum; s >= r; --s) ways[s] += ways[s - r];
    const long w = std::lround(w_plus);
    const double total = std::ldexp(1.0, static_cast<int>(n));
    const double lower = std::accumulate(ways.begin(), ways.begin() + w + 1, 0.0) / total;
    const double upper = std::accumulate(ways.begin() + w, ways.end(), 0.0) / total;
    result.p_value = std::min(1.0, 2.0 * std::min(lower, upper));
    return result;
  }
  // Normal approximation: E W+ = n(n+1)/4, Var W+ = n(n+1)(2n+1)/24 − Σ(t³ − t)/48 (the tie
  // correction; Lehmann, "Nonparametrics", 1975, ch. 3), with 0.5 of continuity correction towards the
  // mean, not past it — a |W+ − E| under 0.5 is no evidence at all.
  const double mean = nd * (nd + 1.0) / 4.0;
  const double variance = nd * (nd + 1.0) * (2.0 * nd + 1.0) / 24.0 - tie_sum / 48.0;
  const double z = std::max(std::fabs(w_plus - mean) - 0.5, 0.0) / std::sqrt(variance);
  result.p_value = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return result;
}

}  // namespace cardiobo
