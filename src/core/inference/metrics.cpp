// The metrics of an estimate (metrics.hpp): Otsu, Dice, RMSE and their combination against a known θ.

#include "cardiobo/inference/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

double otsu_threshold(std::vector<double> values) {
  if (values.empty()) throw InputError("Otsu threshold: no values");
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  double total = 0.0;
  for (double v : values) total += v;
  double best = -1.0, threshold = values.front();
  double below = 0.0;  // sum of the values up to and including k
  for (size_t k = 0; k + 1 < values.size(); ++k) {
    below += values[k];
    if (values[k] == values[k + 1]) continue;  // a split must separate distinct values
    const double n0 = static_cast<double>(k + 1), n1 = n - n0;
    const double m0 = below / n0, m1 = (total - below) / n1;
    const double between = (n0 / n) * (n1 / n) * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, threshold = 0.5 * (values[k] + values[k + 1]);
  }
  return threshold;
}

double dice_coefficient(const std::vector<bool>& a, const std::vector<bool>& b) {
  if (a.size() != b.size()) {
    throw InputError("Dice: masks of different lengths (" + std::to_string(a.size()) + " and " +
                     std::to_string(b.size()) + ")");
  }
  long both = 0, count_a = 0, count_b = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    both += a[i] && b[i];
    count_a += a[i];
    count_b += b[i];
  }
  return count_a + count_b == 0 ? 1.0 : 2.0 * static_cast<double>(both) / static_cast<double>(count_a + count_b);
}

double root_mean_square_error(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  if (a.size() == 0 || a.size() != b.size()) {
    throw InputError("RMSE: fields of " + std::to_string(a.size()) + " and " + std::to_string(b.size()) + " values");
  }
  return std::sqrt((a - b).squaredNorm() / static_cast<double>(a.size()));
}

ThetaSummary summarise_theta(const Eigen::VectorXd& theta) {
  ThetaSummary summary;
  if (theta.size() == 0) return summary;
  summary.threshold = theta.minCoeff() == theta.maxCoeff()
                          ? kTruthInfarctThreshold
                          : otsu_threshold(std::vector<double>(theta.data(), theta.data() + theta.size()));
  long infarcted = 0;
  for (long i = 0; i < theta.size(); ++i) infarcted += theta(i) >= summary.threshold ? 1 : 0;
  summary.infarct_fraction = static_cast<double>(infarcted) / static_cast<double>(theta.size());
  summary.mean_theta = theta.mean();
  return summary;
}

EstimateMetrics compare_with_truth(const Eigen::VectorXd& estimate, const Eigen::VectorXd& truth) {
  if (estimate.size() == 0 || estimate.size() != truth.size()) {
    throw InputError("estimate: the truth θ has " + std::to_string(truth.size()) + " values, the estimate " +
                     std::to_string(estimate.size()));
  }
  EstimateMetrics metrics;
  const long n = estimate.size();
  metrics.rmse = root_mean_square_error(estimate, truth);
  const ThetaSummary summary = summarise_theta(estimate);
  metrics.estimate_threshold = summary.threshold;
  metrics.estimate_infarct_fraction = summary.infarct_fraction;
  std::vector<bool> a(static_cast<size_t>(n)), b(static_cast<size_t>(n));
  long truth_infarcted = 0;
  for (long i = 0; i < n; ++i) {
    a[static_cast<size_t>(i)] = truth(i) >= kTruthInfarctThreshold;
    b[static_cast<size_t>(i)] = estimate(i) >= summary.threshold;
    truth_infarcted += a[static_cast<size_t>(i)] ? 1 : 0;
  }
  metrics.truth_infarct_fraction = static_cast<double>(truth_infarcted) / static_cast<double>(n);
  metrics.dice = dice_coefficient(a, b);
  return metrics;
}

}  // namespace cardiobo
