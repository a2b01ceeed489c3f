// The metrics module (metrics.hpp) against hand-computed cases and an exhaustive threshold search.

#include <gtest/gtest.h>

#include <random>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/metrics.hpp"

namespace cardiobo {
namespace {

/// Otsu by brute force: every midpoint between distinct sorted neighbours, scored by the
/// between-class variance computed from scratch for the two classes it makes.
double exhaustive_otsu(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  double best = -1.0, threshold = values.front();
  for (size_t k = 0; k + 1 < values.size(); ++k) {
    if (values[k] == values[k + 1]) continue;
    const double t = 0.5 * (values[k] + values[k + 1]);
    double n0 = 0, n1 = 0, s0 = 0, s1 = 0;
    for (double v : values) {
      if (v < t) n0 += 1, s0 += v;
      else n1 += 1, s1 += v;
    }
    const double n = n0 + n1, m0 = s0 / n0, m1 = s1 / n1;
    const double between = (n0 / n) * (n1 / n) * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, threshold = t;
  }
  return threshold;
}

TEST(Metrics, OtsuMatchesAnExhaustiveThresholdSearch) {
  std::mt19937 rng(5);
  std::normal_distribution<double> healthy(0.15, 0.03), infarct(0.45, 0.05);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> values;
    const int infarcted = 5 + trial * 7;
    for (int i = 0; i < 300; ++i) values.push_back(i < infarcted ? infarct(rng) : healthy(rng));
    EXPECT_DOUBLE_EQ(otsu_threshold(values), exhaustive_otsu(values)) << "trial " << trial;
  }
}

TEST(Metrics, DiceAndRmseByHand) {
  // Truth infarct {0, 1, 2}; estimate {1, 2, 3}: Dice = 2·2/(3 + 3) = 2/3.
  EXPECT_DOUBLE_EQ(dice_coefficient({true, true, true, false, false}, {false, true, true, true, false}), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(dice_coefficient({false, false}, {false, false}), 1.0);
  // Differences 0.3, 0, −0.1, 0: √((0.09 + 0.01)/4) = √0.025.
  Eigen::VectorXd a(4), b(4);
  a << 0.5, 0.15, 0.15, 0.2;
  b << 0.2, 0.15, 0.25, 0.2;
  EXPECT_NEAR(root_mean_square_error(a, b), std::sqrt(0.025), 1e-15);
  EXPECT_THROW(root_mean_square_error(a, Eigen::VectorXd(3)), InputError);
}

TEST(Metrics, CompareWithTruthThresholdsTheTruthAtTheAuthorsLevelAndTheEstimateByOtsu) {
  // Truth: nodes 0–1 infarcted (0.5 ≥ 0.18), nodes 2–5 healthy. Estimate: Otsu splits {0.45, 0.4,
  // 0.35} from {0.16, 0.15, 0.15}, so the estimated infarct is {0, 1, 2}: Dice = 2·2/(2 + 3) = 0.8.
  Eigen::VectorXd truth(6), estimate(6);
  truth << 0.5, 0.5, 0.15, 0.15, 0.15, 0.15;
  estimate << 0.45, 0.4, 0.35, 0.16, 0.15, 0.15;
  const EstimateMetrics m = compare_with_truth(estimate, truth);
  EXPECT_DOUBLE_EQ(m.dice, 0.8);
  EXPECT_DOUBLE_EQ(m.estimate_threshold, 0.5 * (0.35 + 0.16));
  EXPECT_DOUBLE_EQ(m.truth_infarct_fraction, 2.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.estimate_infarct_fraction, 3.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.rmse, root_mean_square_error(estimate, truth));
}

TEST(Metrics, AUniformFieldIsAllInfarctOrAllHealthyByTheTruthsRule) {
  // Otsu has nothing to split in a uniform field; taking its one value as the threshold would call
  // a uniformly healthy estimate 100 % infarct.
  const Eigen::VectorXd healthy = Eigen::VectorXd::Constant(5, 0.15), infarct = Eigen::VectorXd::Constant(5, 0.5);
  EXPECT_EQ(summarise_theta(healthy).infarct_fraction, 0.0);
  EXPECT_EQ(summarise_theta(infarct).infarct_fraction, 1.0);
  const EstimateMetrics none = compare_with_truth(healthy, healthy);
  EXPECT_EQ(none.dice, 1.0);  // both masks empty
  EXPECT_EQ(none.estimate_infarct_fraction, 0.0);
  EXPECT_EQ(none.rmse, 0.0);
  const EstimateMetrics all = compare_with_truth(infarct, infarct);
  EXPECT_EQ(all.dice, 1.0);
  EXPECT_EQ(all.estimate_infarct_fraction, 1.0);
  EXPECT_EQ(compare_with_truth(healthy, infarct).dice, 0.0);
}

}  // namespace
}  // namespace cardiobo
