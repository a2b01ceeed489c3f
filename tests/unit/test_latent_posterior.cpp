// The posterior sampler, the residual's effective sample count and P(infarct)
// (include/cardiobo/inference/latent_posterior.hpp) against analytic answers.

#include <gtest/gtest.h>

#include <cmath>
#include <Eigen/LU>
#include <limits>
#include <random>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/latent_posterior.hpp"
#include "cardiobo/inference/metrics.hpp"

namespace cardiobo {
namespace {

TEST(PosteriorSampler, MatchesAnAnalyticGaussianPosteriorIn2D) {
  // A correlated Gaussian, N(m, C): the kept chain's mean and covariance within sampling error.
  const Eigen::Vector2d mean(0.7, -1.2);
  Eigen::Matrix2d covariance;
  covariance << 0.30, 0.12, 0.12, 0.10;
  const Eigen::Matrix2d precision = covariance.inverse();
  const auto log_density = [&](const Eigen::VectorXd& z) {
    const Eigen::Vector2d r = z - mean;
    return -0.5 * r.dot(precision * r);
  };
  MetropolisOptions options;
  options.samples = 20000;
  options.thin = 10;
  options.seed = 5;
  const MetropolisChain chain = sample_metropolis(log_density, Eigen::Vector2d(3.0, 3.0), options);
  EXPECT_GT(chain.acceptance, 0.2);
  EXPECT_LT(chain.acceptance, 0.45);
  const Eigen::RowVector2d sample_mean = chain.samples.colwise().mean();
  const MatrixRM centred = chain.samples.rowwise() - sample_mean;
  const Eigen::Matrix2d sample_covariance = centred.transpose() * centred / static_cast<double>(chain.samples.rows() - 1);
  // Thinned by 10 at ~30 % acceptance the samples are nearly independent; allow an effective size
  // of a quarter of the count: standard error of the mean √(C_kk / 5 000).
  for (int k = 0; k < 2; ++k) {
    const double standard_error = std::sqrt(covariance(k, k) / 5000.0);
    EXPECT_NEAR(sample_mean(k), mean(k), 4.0 * standard_error) << "coordinate " << k;
    // The variance's standard error: C_kk √(2 / n_eff).
    EXPECT_NEAR(sample_covariance(k, k), covariance(k, k), 4.0 * covariance(k, k) * std::sqrt(2.0 / 5000.0));
  }
  const double correlation = sample_covariance(0, 1) / std::sqrt(sample_covariance(0, 0) * sample_covariance(1, 1));
  EXPECT_NEAR(correlation, 0.12 / std::sqrt(0.30 * 0.10), 0.05);
  // Deterministic for a seed.
  EXPECT_EQ(sample_metropolis(log_density, Eigen::Vector2d(3.0, 3.0), options).samples, chain.samples);
}

TEST(PosteriorSampler, RefusesBadSettingsAndAnImpossibleStart) {
  const auto flat = [](const Eigen::VectorXd&) { return 0.0; };
  MetropolisOptions options;
  options.thin = 0;
  EXPECT_THROW(sample_metropolis(flat, Eigen::Vector2d::Zero(), options), InputError);
  const auto nowhere = [](const Eigen::VectorXd&) { return -INFINITY; };
  EXPECT_THROW(sample_metropolis(nowhere, Eigen::Vector2d::Zero(), MetropolisOptions{}), InputError);
}

TEST(EffectiveSampleCount, WhiteNoiseCountsEverySampleAndOneWaveformOnlyItsTime) {
  std::mt19937_64 rng(17);
  std::normal_distribution<double> normal;
  const long t = 2000, leads = 10;
  MatrixRM white(t, leads);
  for (long i = 0; i < t; ++i) {
    for (long l = 0; l < leads; ++l) white(i, l) = normal(rng);
  }
  // T·L/(1 + L/T) = 19 900 for independent samples, up to the sampling error of ρ_k and λ.
  EXPECT_NEAR(effective_sample_count(white), 19900.0, 0.1 * 19900.0);

  // An AR(1) series with φ = 0.8 has τ = (1 + φ)/(1 − φ) = 9; copied to every lead, L_eff = 1.
  MatrixRM smooth(t, leads);
  double x = 0.0;
  for (long i = 0; i < t; ++i) {
    x = 0.8 * x + normal(rng);
    for (long l = 0; l < leads; ++l) smooth(i, l) = (1.0 + 0.1 * static_cast<double>(l)) * x;
  }
  const double count = effective_sample_count(smooth);
  EXPECT_NEAR(count, 2000.0 / 9.0, 0.3 * 2000.0 / 9.0);
}

TEST(InfarctProbability, IsZeroOrOneForAPointMassAndTheFractionOtherwise) {
  // Every sample the same field: P is that field's own Otsu mask.
  Eigen::VectorXd field(6);
  field << 0.15, 0.16, 0.5, 0.45, 0.2, 0.15;
  const MatrixRM point_mass = field.replicate(1, 4);
  const Eigen::VectorXd p = infarct_probability(point_mass);
  const double threshold = otsu_threshold(std::vector<double>(field.data(), field.data() + field.size()));
  for (long i = 0; i < field.size(); ++i) EXPECT_EQ(p(i), field(i) >= threshold ? 1.0 : 0.0) << i;
  // Two fields whose infarcts overlap: P = ½ where one holds the node, 1 where both, 0 where neither.
  MatrixRM two(4, 2);
  two << 0.5, 0.15, 0.5, 0.5, 0.15, 0.5, 0.15, 0.15;
  EXPECT_EQ(infarct_probability(two), Eigen::Vector4d(0.5, 1.0, 0.5, 0.0));
}

TEST(ReliabilityTable, CountsNodesAndInfarctsPerBin) {
  const Eigen::VectorXd p = (Eigen::VectorXd(5) << 0.05, 0.07, 0.55, 0.95, 1.0).finished();
  const std::vector<bool> truth = {false, true, true, true, true};
  const std::vector<ReliabilityBin> table = reliability_table(p, truth, 10);
  ASSERT_EQ(table.size(), 10u);
  EXPECT_EQ(table[0].nodes, 2);
  EXPECT_EQ(table[0].infarcted, 1);
  EXPECT_NEAR(table[0].mean_probability(), 0.06, 1e-12);
  EXPECT_EQ(table[5].nodes, 1);
  EXPECT_EQ(table[9].nodes, 2);  // 1.0 falls in the last, closed bin
  EXPECT_EQ(table[9].infarcted, 2);
  EXPECT_THROW(reliability_table(p, {true}, 10), InputError);
}

TEST(ReliabilityTable, PoolsCasesAsOneTableOfAllTheirNodes) {
  const Eigen::VectorXd p1 = (Eigen::VectorXd(3) << 0.05, 0.55, 0.95).finished();
  const Eigen::VectorXd p2 = (Eigen::VectorXd(2) << 0.01, 0.52).finished();
  const std::vector<bool> t1 = {false, true, true}, t2 = {true, false};
  std::vector<ReliabilityBin> pooled;
  pool_reliability(pooled, reliability_table(p1, t1, 10));
  pool_reliability(pooled, reliability_table(p2, t2, 10));
  const Eigen::VectorXd p = (Eigen::VectorXd(5) << 0.05, 0.55, 0.95, 0.01, 0.52).finished();
  const std::vector<ReliabilityBin> all = reliability_table(p, {false, true, true, true, false}, 10);
  ASSERT_EQ(pooled.size(), all.size());
  for (size_t k = 0; k < all.size(); ++k) {
    EXPECT_EQ(pooled[k].nodes, all[k].nodes) << k;
    EXPECT_EQ(pooled[k].infarcted, all[k].infarcted) << k;
    EXPECT_NEAR(pooled[k].mean_probability(), all[k].mean_probability(), 1e-15) << k;
  }
  EXPECT_NEAR(pooled[5].mean_probability(), 0.535, 1e-12);
  EXPECT_THROW(pool_reliability(pooled, reliability_table(p1, t1, 5)), InputError);
}

}  // namespace
}  // namespace cardiobo

namespace cardiobo {
namespace {

TEST(LatentUncertainty, RecoversTheAnalyticPosteriorOfAQuadraticMisfitAtEveryTemperature) {
  // f(z) = −M (1 + ‖z − c‖²/ρ²) and a white-noise residual: the posterior, its likelihood tempered
  // by T, is Gaussian with precision a = n_eff/(T ρ²) + 1 and mean (n_eff/(T ρ²)) c / a per coordinate. The decoder infarcts node i
  // when z₀ > c_i (two more nodes always healthy and always infarct keep Otsu's threshold between
  // the levels), so P(infarct)_i = P(z₀ > c_i) = Φ((m₀ − c_i)√a).
  const double misfit = 10.0, rho2 = 20000.0;
  const Eigen::Vector2d centre(1.2, -0.8);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uniform(-4.0, 4.0);
  MatrixRM points(80, 2);
  Eigen::VectorXd values(80);
  for (long i = 0; i < 80; ++i) {
    points(i, 0) = uniform(rng);
    points(i, 1) = uniform(rng);
    values(i) = -misfit * (1.0 + (points.row(i).transpose() - centre).squaredNorm() / rho2);
  }
  std::normal_distribution<double> normal;
  MatrixRM residual(2000, 10);
  for (long i = 0; i < residual.size(); ++i) residual.data()[i] = normal(rng);
  const std::vector<double> cuts = {-1.0, -0.5, 0.0, 0.5, 1.0};
  const auto decode = [&](const MatrixRM& z) {
    MatrixRM theta(static_cast<long>(cuts.size()) + 2, z.rows());
    for (long s = 0; s < z.rows(); ++s) {
      for (size_t i = 0; i < cuts.size(); ++i) theta(static_cast<long>(i), s) = z(s, 0) > cuts[i] ? 0.5 : 0.15;
      theta(static_cast<long>(cuts.size()), s) = 0.15;
      theta(static_cast<long>(cuts.size()) + 1, s) = 0.5;
    }
    return theta;
  };
  for (const double temperature : {1.0, 8.0}) {
    LatentUncertaintyOptions options;
    options.chain.samples = 4000;
    options.temperature = temperature;
    const LatentUncertainty u = latent_uncertainty(points, values, residual, decode, options);
    EXPECT_EQ(u.samples, 4000);
    EXPECT_EQ(u.temperature, temperature);
    EXPECT_DOUBLE_EQ(u.best_misfit, -values.maxCoeff());
    const double weight = u.effective_samples / (temperature * rho2);
    const double a = weight + 1.0, mean0 = weight * centre(0) / a;
    for (size_t i = 0; i < cuts.size(); ++i) {
      const double expected = 0.5 * std::erfc(-(mean0 - cuts[i]) * std::sqrt(a) / std::sqrt(2.0));
      EXPECT_NEAR(u.infarct_probability(static_cast<long>(i)), expected, 0.04) << "T " << temperature << ", cut " << cuts[i];
    }
    EXPECT_EQ(u.infarct_probability(static_cast<long>(cuts.size())), 0.0);
    EXPECT_EQ(u.infarct_probability(static_cast<long>(cuts.size()) + 1), 1.0);
  }
  LatentUncertaintyOptions frozen;
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    frozen.temperature = bad;
    EXPECT_THROW(latent_uncertainty(points, values, residual, decode, frozen), InputError) << bad;
  }
}

TEST(Calibration, ScoresOfSeveralCasesPoolTheirNodes) {
  // Two cases of different sizes: the Brier score is over all six nodes (not the mean of the two
  // cases'), the table holds every node, the Dice of P ≥ ½ is per case.
  const Eigen::VectorXd a = (Eigen::VectorXd(2) << 1.0, 0.0).finished();
  const Eigen::VectorXd b = (Eigen::VectorXd(4) << 0.5, 0.5, 0.9, 0.1).finished();
  const ProbabilityScore score = score_infarct_probability({a, b}, {{true, true}, {true, false, true, false}});
  EXPECT_DOUBLE_EQ(score.brier, (0.0 + 1.0 + 0.25 + 0.25 + 0.01 + 0.01) / 6.0);
  EXPECT_EQ(score.nodes, 6);
  ASSERT_EQ(score.half_dice.size(), 2u);
  EXPECT_DOUBLE_EQ(score.half_dice[0], 2.0 * 1 / (1 + 2));
  EXPECT_DOUBLE_EQ(score.half_dice[1], 2.0 * 2 / (3 + 2));
  long nodes = 0;
  for (const ReliabilityBin& bin : score.reliability) nodes += bin.nodes;
  EXPECT_EQ(nodes, 6);
  EXPECT_THROW(score_infarct_probability({}, {}), InputError);
  EXPECT_THROW(score_infarct_probability({a}, {{true}}), InputError);
}

TEST(Calibration, TheBrierScoreAndTheFirstBinOffTheDiagonal) {
  const Eigen::VectorXd p = (Eigen::VectorXd(4) << 0.0, 1.0, 0.5, 0.5).finished();
  EXPECT_DOUBLE_EQ(brier_score(p, {false, true, true, false}), (0.25 + 0.25) / 4.0);
  EXPECT_DOUBLE_EQ(brier_score(p, {true, false, true, false}), (1.0 + 1.0 + 0.25 + 0.25) / 4.0);
  EXPECT_THROW(brier_score(p, {true}), InputError);

  // 100 nodes at P 0.05 of which 5 infarcted (on the diagonal), 10 at P 0.95 of which 5 (0.45 off)
  // and 1 at P 0.45 of which none (off, but under 1 % of the nodes).
  Eigen::VectorXd probability(111);
  std::vector<bool> truth(111, false);
  for (long i = 0; i < 111; ++i) probability(i) = i < 100 ? 0.05 : (i < 110 ? 0.95 : 0.45);
  for (long i : {0, 1, 2, 3, 4, 100, 101, 102, 103, 104}) truth[static_cast<size_t>(i)] = true;
  const std::vector<ReliabilityBin> table = reliability_table(probability, truth);
  const ReliabilityBin* off = miscalibrated_bin(table);
  ASSERT_NE(off, nullptr);
  EXPECT_DOUBLE_EQ(off->low, 0.9);
  for (long i : {105, 106, 107, 108}) truth[static_cast<size_t>(i)] = true;  // 9 of 10 at 0.95
  EXPECT_EQ(miscalibrated_bin(reliability_table(probability, truth)), nullptr);
  EXPECT_NE(miscalibrated_bin(reliability_table(probability, truth), 0.001), nullptr) << "the lone 0.45 node counts";
}

}  // namespace
}  // namespace cardiobo
