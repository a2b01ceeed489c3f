// Tests of include/cardiobo/learning/latent_prior.hpp: the KL divergence between Gaussians (hand-computed
// values, Monte-Carlo), the Post-1 prior (the paper's closed-form moments, Monte-Carlo sampling of
// the aggregate posterior), Bregman k-means for Post-K (monotone objective, determinism, recovery
// of separated blobs, K = 1 and K ≥ n, empty clusters, underflowing variances), the mixture
// density and the Mahalanobis prior penalty of the acquisition (hand values, a direct formula,
// finite differences), the flat arrays for HDF5, and the refusal of bad input.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/learning/latent_prior.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::expect_error;

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();
constexpr double kPi = 3.14159265358979323846;

std::uint64_t announce_seed(std::uint64_t seed) {
  std::printf("[ seed     ] %llu\n", static_cast<unsigned long long>(seed));
  return seed;
}

/// Encoder outputs: n rows of μ_i and log σ²_i, and the blob each row was drawn from.
struct Encodings {
  MatrixRM means;
  MatrixRM log_variances;
  std::vector<long> blob;
};

/// Blobs of encoder outputs: blob b gets counts[b] rows with μ_i = centre_b + spread·N(0, I) and
/// log σ²_i uniform in [log_variance_low, log_variance_high] per coordinate.
Encodings blobs(const std::vector<Eigen::VectorXd>& centres, const std::vector<long>& counts, double spread,
                double log_variance_low, double log_variance_high, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(log_variance_low, log_variance_high);
  const long d = centres.front().size();
  long n = 0;
  for (long c : counts) n += c;
  Encodings e{MatrixRM(n, d), MatrixRM(n, d), {}};
  long row = 0;
  for (size_t b = 0; b < centres.size(); ++b) {
    for (long k = 0; k < counts[b]; ++k, ++row) {
      for (long j = 0; j < d; ++j) {
        e.means(row, j) = centres[b](j) + spread * gauss(rng);
        e.log_variances(row, j) = uniform(rng);
      }
      e.blob.push_back(static_cast<long>(b));
    }
  }
  return e;
}

/// A random symmetric positive-definite d×d matrix with eigenvalues in [low, high].
Eigen::MatrixXd random_spd(long d, double low, double high, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(low, high);
  Eigen::MatrixXd a(d, d);
  for (long i = 0; i < d; ++i) {
    for (long j = 0; j < d; ++j) a(i, j) = gauss(rng);
  }
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(a).householderQ();
  Eigen::VectorXd values(d);
  for (long i = 0; i < d; ++i) values(i) = uniform(rng);
  const Eigen::MatrixXd m = q * values.asDiagonal() * q.transpose();
  return 0.5 * (m + m.transpose());
}

/// A random K-component mixture in d dimensions, covariance eigenvalues in [0.1, 10] (condition ≤ 100).
GaussianMixture random_mixture(long components, long d, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 2.0);
  std::uniform_real_distribution<double> uniform(0.2, 1.0);
  GaussianMixture m;
  double total = 0.0;
  for (long k = 0; k < components; ++k) {
    m.weights.push_back(uniform(rng));
    total += m.weights.back();
    Eigen::VectorXd mean(d);
    for (long j = 0; j < d; ++j) mean(j) = gauss(rng);
    m.means.push_back(mean);
    m.covariances.push_back(random_spd(d, 0.1, 10.0, rng));
  }
  for (double& w : m.weights) w /= total;
  return m;
}

/// Samples from the aggregate posterior (1/n) Σ_i N(μ_i, diag σ²_i).
MatrixRM sample_aggregate(const Encodings& e, long samples, std::mt19937_64& rng) {
  std::uniform_int_distribution<long> pick(0, e.means.rows() - 1);
  std::normal_distribution<double> gauss(0.0, 1.0);
  MatrixRM z(samples, e.means.cols());
  for (long s = 0; s < samples; ++s) {
    const long i = pick(rng);
    for (long j = 0; j < e.means.cols(); ++j) z(s, j) = e.means(i, j) + std::exp(0.5 * e.log_variances(i, j)) * gauss(rng);
  }
  return z;
}

/// diag σ²_i with std::exp, as the library forms it (so singleton covariances compare exactly).
Eigen::MatrixXd diagonal_covariance(const Encodings& e, long i) {
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(e.log_variances.cols(), e.log_variances.cols());
  for (long j = 0; j < e.log_variances.cols(); ++j) covariance(j, j) = std::exp(e.log_variances(i, j));
  return covariance;
}

std::vector<Eigen::VectorXd> three_centres() {
  return {Eigen::Vector2d(-5.0, 0.0), Eigen::Vector2d(5.0, 0.0), Eigen::Vector2d(0.0, 7.0)};
}

// ---- KL divergence ------------------------------------------------------------------------------

// Reference: ½[tr(Σ_q⁻¹Σ_p) + Δμᵀ Σ_q⁻¹ Δμ − d + log(det Σ_q / det Σ_p)] by hand.
// 1-D: p = N(0, 1), q = N(1, 4): ½[1/4 + 1/4 − 1 + log 4].
// 2-D: p = N(0, [[2,1],[1,2]]), q = N((1,−1), diag(1, 4)): ½[2.5 + 1.25 − 2 + log(4/3)].
// A handful of operations on O(1) numbers: 1e-14 is about 50 ulps.
TEST(KlDivergence, MatchesHandComputedValues) {
  EXPECT_NEAR(kl_divergence(Eigen::VectorXd::Zero(1), Eigen::MatrixXd::Identity(1, 1), Eigen::VectorXd::Ones(1),
                            Eigen::MatrixXd::Constant(1, 1, 4.0)),
              0.4431471805599453, 1e-14);
  Eigen::Matrix2d sigma_p;
  sigma_p << 2.0, 1.0, 1.0, 2.0;
  EXPECT_NEAR(kl_divergence(Eigen::Vector2d::Zero(), sigma_p, Eigen::Vector2d(1.0, -1.0), Eigen::Vector2d(1.0, 4.0).asDiagonal().toDenseMatrix()),
              1.0188410362258904, 1e-14);
  // KL(p ‖ p) = 0; the terms cancel to rounding of O(d) numbers.
  EXPECT_NEAR(kl_divergence(Eigen::Vector2d(0.3, -2.0), sigma_p, Eigen::Vector2d(0.3, -2.0), sigma_p), 0.0, 1e-14);
}

// Reference: KL(p ‖ q) = E_p[log p(z) − log q(z)], estimated from M samples of p with full 3-D
// covariances; tolerance 5 standard errors of that mean (estimated from the same samples).
TEST(KlDivergence, MatchesMonteCarloEstimate) {
  std::mt19937_64 rng(announce_seed(20250101));
  const long d = 3;
  const Eigen::MatrixXd sigma_p = random_spd(d, 0.3, 3.0, rng);
  const Eigen::MatrixXd sigma_q = random_spd(d, 0.5, 4.0, rng);
  const Eigen::Vector3d mean_p(0.2, -0.4, 1.0);
  const Eigen::Vector3d mean_q(-0.5, 0.3, 0.4);
  const GaussianMixtureDensity p(GaussianMixture{{1.0}, {mean_p}, {sigma_p}});
  const GaussianMixtureDensity q(GaussianMixture{{1.0}, {mean_q}, {sigma_q}});
  const Eigen::MatrixXd root = sigma_p.llt().matrixL();
  std::normal_distribution<double> gauss(0.0, 1.0);
  const long samples = 200000;
  double sum = 0.0;
  double sum_squares = 0.0;
  for (long s = 0; s < samples; ++s) {
    const Eigen::VectorXd z = mean_p + root * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    const double log_ratio = p.log_density(z) - q.log_density(z);
    sum += log_ratio;
    sum_squares += log_ratio * log_ratio;
  }
  const double estimate = sum / samples;
  const double standard_error = std::sqrt((sum_squares / samples - estimate * estimate) / samples);
  EXPECT_NEAR(kl_divergence(mean_p, sigma_p, mean_q, sigma_q), estimate, 5.0 * standard_error);
}

TEST(KlDivergence, RefusesBadCovariances) {
  Eigen::Matrix2d indefinite;
  indefinite << 1.0, 2.0, 2.0, 1.0;
  expect_error<InputError>([&] { kl_divergence(Eigen::Vector2d::Zero(), indefinite, Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity()); },
                           {"Σ_p is not positive-definite"});
  expect_error<InputError>([&] { kl_divergence(Eigen::Vector2d::Zero(), Eigen::Matrix3d::Identity(), Eigen::Vector2d::Zero(), Eigen::Matrix2d::Identity()); },
                           {"sizes disagree"});
}

// ---- Post-1 -------------------------------------------------------------------------------------

// Reference: the paper's formula, computed directly: μ = mean μ_i, Σ = mean(diag σ²_i + μ_i μ_iᵀ) − μ μᵀ.
// The implementation uses the centred form; the two differ by the rounding of n-term sums and
// of the subtraction, ≤ 4 n ε times the largest second moment.
TEST(Post1Prior, EqualsTheClosedFormMoments) {
  std::mt19937_64 rng(announce_seed(7));
  const Encodings e = blobs({Eigen::Vector3d(1.0, -2.0, 0.5), Eigen::Vector3d(-3.0, 1.0, 2.0)}, {120, 80}, 0.8, -4.0, 0.5, rng);
  const long n = e.means.rows();
  const LatentPriorFit fit = post1_prior(e.means, e.log_variances);
  ASSERT_EQ(fit.mixture.components(), 1);
  EXPECT_TRUE(fit.floored_components.empty());
  EXPECT_EQ(fit.mixture.weights[0], 1.0);

  Eigen::VectorXd mean = Eigen::VectorXd::Zero(3);
  Eigen::MatrixXd second_moment = Eigen::MatrixXd::Zero(3, 3);
  for (long i = 0; i < n; ++i) {
    const Eigen::VectorXd mu = e.means.row(i).transpose();
    mean += mu / static_cast<double>(n);
    second_moment += (diagonal_covariance(e, i) + mu * mu.transpose()) / static_cast<double>(n);
  }
  const Eigen::MatrixXd covariance = second_moment - mean * mean.transpose();
  const double tolerance = 4.0 * n * kEpsilon * second_moment.cwiseAbs().maxCoeff();
  EXPECT_LE((fit.mixture.means[0] - mean).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_LE((fit.mixture.covariances[0] - covariance).cwiseAbs().maxCoeff(), tolerance);
}

// Reference: the mean and covariance of M samples of the aggregate posterior (1/n) Σ N(μ_i, diag σ²_i).
// Tolerance: 5 standard errors per entry, each estimated from the samples (the mixture is far
// from Gaussian, so the Gaussian formula for the error of a sample covariance would not hold).
TEST(Post1Prior, MatchesMonteCarloMomentsOfTheAggregatePosterior) {
  std::mt19937_64 rng(announce_seed(11));
  const Encodings e = blobs(three_centres(), {40, 25, 15}, 0.5, -2.0, 0.0, rng);
  const LatentPriorFit fit = post1_prior(e.means, e.log_variances);
  const long samples = 400000;
  const MatrixRM z = sample_aggregate(e, samples, rng);
  const Eigen::RowVectorXd sample_mean = z.colwise().mean();
  const MatrixRM centred = z.rowwise() - sample_mean;
  for (long j = 0; j < 2; ++j) {
    const double standard_error = std::sqrt(centred.col(j).squaredNorm() / samples / samples);
    EXPECT_NEAR(fit.mixture.means[0](j), sample_mean(j), 5.0 * standard_error) << "mean " << j;
    for (long k = 0; k < 2; ++k) {
      const Eigen::ArrayXd products = centred.col(j).array() * centred.col(k).array();
      const double estimate = products.mean();
      const double spread = std::sqrt((products - estimate).square().mean() / samples);
      EXPECT_NEAR(fit.mixture.covariances[0](j, k), estimate, 5.0 * spread) << "covariance " << j << "," << k;
    }
  }
}

// σ² = e^−50 ≈ 2e-22 is tiny but representable: nothing is floored. σ² = e^−800 underflows to 0,
// which the other outputs' scatter still dominates: the result stays positive-definite unfloored.
TEST(Post1Prior, AcceptsVeryNegativeLogVariancesWithoutAFloor) {
  std::mt19937_64 rng(announce_seed(13));
  Encodings e = blobs(three_centres(), {5, 5, 5}, 0.5, -50.0, -50.0, rng);
  e.log_variances.row(3).setConstant(-800.0);
  const LatentPriorFit fit = post1_prior(e.means, e.log_variances);
  EXPECT_TRUE(fit.floored_components.empty());
  EXPECT_NO_THROW(GaussianMixtureDensity{fit.mixture});
}

// ---- Bregman k-means (Post-K) --------------------------------------------------------------------

// Reference: each assignment and each moment-matching update minimises Σ KL(p_i ‖ q_c(i)) over its
// own variables (Banerjee et al. 2005), so the recorded objective never rises. Allowed slack:
// the rounding of a mean of n KL values, 1e-12 relative (n ε ≈ 1e-13 for these n).
TEST(PostKPrior, ObjectiveNeverIncreases) {
  std::mt19937_64 rng(announce_seed(17));
  const std::vector<Encodings> data_sets = {
      blobs(three_centres(), {100, 60, 40}, 1.5, -3.0, 0.0, rng),
      blobs({Eigen::Vector2d(0.0, 0.0)}, {300}, 1.0, -2.0, 0.0, rng),  // one cloud: clusters are not obvious
      blobs({Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(1.0, 2.0, -1.0)}, {150, 150}, 1.2, -8.0, 1.0, rng),
  };
  for (size_t set = 0; set < data_sets.size(); ++set) {
    for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
      const PostKFit fit = postk_prior(data_sets[set].means, data_sets[set].log_variances, 10, seed);
      ASSERT_FALSE(fit.objective.empty());
      EXPECT_TRUE(fit.converged) << "data set " << set << ", seed " << seed;
      EXPECT_TRUE(fit.floored_components.empty());
      EXPECT_EQ(static_cast<long>(fit.objective.size()), fit.iterations);
      for (size_t t = 1; t < fit.objective.size(); ++t) {
        EXPECT_LE(fit.objective[t], fit.objective[t - 1] + 1e-12 * std::abs(fit.objective[t - 1]))
            << "data set " << set << ", seed " << seed << ", iteration " << t;
      }
    }
  }
}

// Reference: the final objective recomputed with the general (full-covariance) kl_divergence.
// Both evaluate the same formula in different orders: 1e-12 relative.
TEST(PostKPrior, ObjectiveIsTheMeanKlToTheAssignedCentroid) {
  std::mt19937_64 rng(announce_seed(19));
  const Encodings e = blobs(three_centres(), {50, 30, 20}, 2.0, -3.0, 0.0, rng);
  const PostKFit fit = postk_prior(e.means, e.log_variances, 4, 9);
  double total = 0.0;
  for (long i = 0; i < e.means.rows(); ++i) {
    const size_t c = static_cast<size_t>(fit.assignments[static_cast<size_t>(i)]);
    total += kl_divergence(e.means.row(i).transpose(), diagonal_covariance(e, i), fit.mixture.means[c], fit.mixture.covariances[c]);
  }
  EXPECT_NEAR(fit.objective.back(), total / e.means.rows(), 1e-12 * fit.objective.back());
}

TEST(PostKPrior, IsDeterministicPerSeed) {
  std::mt19937_64 rng(announce_seed(23));
  const Encodings e = blobs({Eigen::Vector2d(0.0, 0.0)}, {250}, 1.0, -2.0, 0.0, rng);
  const PostKFit first = postk_prior(e.means, e.log_variances, 10, 42);
  const PostKFit second = postk_prior(e.means, e.log_variances, 10, 42);
  EXPECT_EQ(first.assignments, second.assignments);
  EXPECT_EQ(first.objective, second.objective);
  EXPECT_EQ(first.mixture.weights, second.mixture.weights);
  for (size_t k = 0; k < first.mixture.means.size(); ++k) {
    EXPECT_EQ(first.mixture.means[k], second.mixture.means[k]);
    EXPECT_EQ(first.mixture.covariances[k], second.mixture.covariances[k]);
  }
}

// Three blobs 10 apart with spread 0.3: every seed must find them. Reference: the blob labels
// (exact recovery, so the weights are exactly the blob fractions), and each centroid mean near
// its blob centre within 5 standard errors of a sample mean of m points, 5 · 0.3/√m per axis.
TEST(PostKPrior, RecoversWellSeparatedBlobs) {
  std::mt19937_64 rng(announce_seed(29));
  const std::vector<long> counts = {150, 90, 60};
  const Encodings e = blobs(three_centres(), counts, 0.3, -3.0, -1.0, rng);
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u, 6u}) {
    const PostKFit fit = postk_prior(e.means, e.log_variances, 3, seed);
    ASSERT_EQ(fit.mixture.components(), 3);
    EXPECT_TRUE(fit.converged);
    std::vector<long> cluster_of_blob(3, -1);
    for (size_t i = 0; i < e.blob.size(); ++i) {
      long& expected = cluster_of_blob[static_cast<size_t>(e.blob[i])];
      if (expected < 0) expected = fit.assignments[i];
      EXPECT_EQ(fit.assignments[i], expected) << "seed " << seed << ", output " << i;
    }
    for (size_t b = 0; b < 3; ++b) {
      const size_t c = static_cast<size_t>(cluster_of_blob[b]);
      EXPECT_DOUBLE_EQ(fit.mixture.weights[c], static_cast<double>(counts[b]) / 300.0);
      const double tolerance = 5.0 * 0.3 / std::sqrt(static_cast<double>(counts[b]));
      EXPECT_LE((fit.mixture.means[c] - three_centres()[b]).cwiseAbs().maxCoeff(), tolerance) << "seed " << seed << ", blob " << b;
    }
  }
}

// K = 1: one cluster holding everything; its moment-matched centroid is Post-1, by the same code
// path, so the values agree exactly.
TEST(PostKPrior, OneComponentEqualsPost1) {
  std::mt19937_64 rng(announce_seed(31));
  const Encodings e = blobs(three_centres(), {30, 20, 10}, 0.7, -3.0, 0.0, rng);
  const PostKFit k1 = postk_prior(e.means, e.log_variances, 1, 5);
  const LatentPriorFit post1 = post1_prior(e.means, e.log_variances);
  ASSERT_EQ(k1.mixture.components(), 1);
  EXPECT_EQ(k1.mixture.weights[0], 1.0);
  EXPECT_EQ(k1.mixture.means[0], post1.mixture.means[0]);
  EXPECT_EQ(k1.mixture.covariances[0], post1.mixture.covariances[0]);
  EXPECT_TRUE(k1.converged);
  EXPECT_EQ(k1.iterations, 1);
}

// K ≥ n: one cluster per output, i.e. the aggregate posterior itself; singleton moment matching is
// exact (mean of one value, zero scatter), and every KL(p_i ‖ p_i) is 0 up to rounding of O(d) terms.
TEST(PostKPrior, AtLeastAsManyComponentsAsOutputsGivesTheAggregatePosterior) {
  std::mt19937_64 rng(announce_seed(37));
  const Encodings e = blobs(three_centres(), {3, 2, 2}, 1.0, -3.0, 0.0, rng);
  for (long k : {7L, 10L}) {
    const PostKFit fit = postk_prior(e.means, e.log_variances, k, 3);
    ASSERT_EQ(fit.mixture.components(), 7);
    std::vector<bool> used(7, false);
    for (long i = 0; i < 7; ++i) {
      const size_t c = static_cast<size_t>(fit.assignments[static_cast<size_t>(i)]);
      EXPECT_FALSE(used[c]);
      used[c] = true;
      EXPECT_EQ(fit.mixture.weights[c], 1.0 / 7.0);
      EXPECT_EQ(fit.mixture.means[c], Eigen::VectorXd(e.means.row(i).transpose()));
      EXPECT_EQ(fit.mixture.covariances[c], diagonal_covariance(e, i));
    }
    EXPECT_NEAR(fit.objective.back(), 0.0, 1e-14);
  }
}

// Fewer distinct outputs (2) than K (4): k-means++ runs out of positive divergences and clusters
// fall empty; each is re-seeded from the farthest output, so every cluster keeps a member.
TEST(PostKPrior, HandlesEmptyClustersDeterministically) {
  MatrixRM means(6, 2);
  MatrixRM log_variances(6, 2);
  for (long i = 0; i < 6; ++i) {
    means.row(i) = i < 3 ? Eigen::RowVector2d(-1.0, 0.5) : Eigen::RowVector2d(2.0, 1.0);
    log_variances.row(i) = i < 3 ? Eigen::RowVector2d(-1.0, -2.0) : Eigen::RowVector2d(-0.5, 0.0);
  }
  const PostKFit fit = postk_prior(means, log_variances, 4, 1);
  const PostKFit again = postk_prior(means, log_variances, 4, 1);
  EXPECT_EQ(fit.assignments, again.assignments);
  ASSERT_EQ(fit.mixture.components(), 4);
  EXPECT_GT(fit.reseeded_clusters, 0);
  double total = 0.0;
  for (double w : fit.mixture.weights) {
    EXPECT_GT(w, 0.0);
    total += w;
  }
  EXPECT_NEAR(total, 1.0, 4 * kEpsilon);
  EXPECT_NO_THROW(GaussianMixtureDensity{fit.mixture});
}

// σ² = e^−800 underflows to 0: that output's own cluster (K = n) has a zero covariance, which is
// floored, reported, and yields a valid density; σ² = e^−50 is representable and is not floored.
TEST(PostKPrior, FloorsOnlyCovariancesThatUnderflowAndReportsThem) {
  MatrixRM means(4, 2);
  means << 0.0, 0.0, 1.0, 0.5, -1.0, 2.0, 0.5, -1.5;
  MatrixRM log_variances(4, 2);
  log_variances << -1.0, -1.0, -50.0, -50.0, -800.0, -800.0, -0.5, -2.0;
  const PostKFit fit = postk_prior(means, log_variances, 4, 2);
  ASSERT_EQ(fit.floored_components.size(), 1u);
  EXPECT_EQ(fit.floored_components[0], fit.assignments[2]);
  for (double value : fit.objective) EXPECT_TRUE(std::isfinite(value));
  EXPECT_NO_THROW(GaussianMixtureDensity{fit.mixture});
  const Eigen::MatrixXd& tiny = fit.mixture.covariances[static_cast<size_t>(fit.assignments[1])];
  EXPECT_EQ(tiny, Eigen::MatrixXd(Eigen::Vector2d::Constant(std::exp(-50.0)).asDiagonal()));
}

// ---- mixture density and prior penalty ------------------------------------------------------------

// Reference, by hand: w = (0.3, 0.7), N((0,0), I) and N((1,1), [[2, .5], [.5, 1]]) at z = (1, 0.5):
// log[0.3 e^−0.625 / 2π + 0.7 e^−(0.5/1.75)/2 / (2π √1.75)]. About 50 ulps for a dozen operations.
TEST(GaussianMixtureDensity, LogDensityMatchesHandValue) {
  Eigen::Matrix2d sigma;
  sigma << 2.0, 0.5, 0.5, 1.0;
  const GaussianMixtureDensity density(GaussianMixture{{0.3, 0.7}, {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)}, {Eigen::Matrix2d::Identity(), sigma}});
  EXPECT_NEAR(density.log_density(Eigen::Vector2d(1.0, 0.5)), -2.3170633732610284, 1e-14);
  // Far away both terms underflow as densities; log-sum-exp keeps the log exact. The narrower
  // component is negligible there (e^−4400 relative), so the value is the wide one's log term.
  const Eigen::Vector2d far(100.0, 100.0);
  const Eigen::Vector2d offset = far - Eigen::Vector2d(1, 1);
  const double wide = std::log(0.7) - std::log(2.0 * kPi * std::sqrt(1.75)) - 0.5 * offset.dot(sigma.inverse() * offset);
  EXPECT_NEAR(density.log_density(far), wide, 1e-12 * std::abs(wide));
}

// Reference: Σ w_k (z − μ_k)ᵀ Σ_k⁻¹ (z − μ_k) with explicit inverses. Covariance condition ≤ 100,
// so both evaluations agree to ~cond · d · ε ≈ 1e-13 relative; 1e-11 leaves headroom.
TEST(GaussianMixtureDensity, PriorPenaltyMatchesTheDirectFormula) {
  std::mt19937_64 rng(announce_seed(41));
  const GaussianMixture mixture = random_mixture(4, 3, rng);
  const GaussianMixtureDensity density(mixture);
  std::normal_distribution<double> gauss(0.0, 3.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d z(gauss(rng), gauss(rng), gauss(rng));
    double direct = 0.0;
    for (size_t k = 0; k < 4; ++k) {
      const Eigen::VectorXd offset = z - mixture.means[k];
      direct += mixture.weights[k] * offset.dot(mixture.covariances[k].inverse() * offset);
    }
    EXPECT_NEAR(density.prior_penalty(z), direct, 1e-11 * direct);
  }
  // N(0, I): the penalty is ‖z‖².
  const GaussianMixtureDensity isotropic(isotropic_prior(3));
  EXPECT_DOUBLE_EQ(isotropic.prior_penalty(Eigen::Vector3d(1.0, -2.0, 0.5)), 5.25);
}

// Reference: central differences. The penalty is quadratic, so they have no truncation error;
// the rounding error is ~ε |P| / h = 2e-13 |P| for h = 1e-3, bounded here by 1e-8 (|P|+1).
TEST(GaussianMixtureDensity, PriorPenaltyGradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(announce_seed(43));
  const GaussianMixtureDensity density(random_mixture(3, 3, rng));
  const Eigen::Vector3d z(0.7, -1.3, 2.1);
  const Eigen::VectorXd gradient = density.prior_penalty_gradient(z);
  const double h = 1e-3;
  for (long j = 0; j < 3; ++j) {
    Eigen::Vector3d up = z, down = z;
    up(j) += h;
    down(j) -= h;
    const double difference = (density.prior_penalty(up) - density.prior_penalty(down)) / (2.0 * h);
    EXPECT_NEAR(gradient(j), difference, 1e-8 * (density.prior_penalty(z) + 1.0)) << "coordinate " << j;
  }
}

TEST(GaussianMixtureDensity, RefusesInvalidMixtures) {
  Eigen::Matrix2d indefinite;
  indefinite << 1.0, 2.0, 2.0, 1.0;
  Eigen::Matrix2d asymmetric;
  asymmetric << 2.0, 0.5, -0.5, 2.0;
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  const Eigen::Matrix2d identity = Eigen::Matrix2d::Identity();
  expect_error<InputError>([&] { GaussianMixtureDensity(GaussianMixture{{1.0}, {zero}, {indefinite}}); }, {"component 0: covariance is not positive-definite"});
  expect_error<InputError>([&] { GaussianMixtureDensity(GaussianMixture{{1.0}, {zero}, {asymmetric}}); }, {"not symmetric"});
  expect_error<InputError>([&] { GaussianMixtureDensity(GaussianMixture{{0.5, 0.6}, {zero, zero}, {identity, identity}}); }, {"weights sum to"});
  expect_error<InputError>([&] { GaussianMixtureDensity(GaussianMixture{{1.5, -0.5}, {zero, zero}, {identity, identity}}); }, {"weight -0.5"});
  expect_error<InputError>([&] { GaussianMixtureDensity(GaussianMixture{{1.0}, {zero}, {Eigen::Matrix3d::Identity()}}); }, {"expected 2×2"});
  expect_error<InputError>([&] { GaussianMixtureDensity(GaussianMixture{{}, {}, {}}); }, {"no components"});
  const GaussianMixtureDensity density(isotropic_prior(2));
  expect_error<InputError>([&] { density.prior_penalty(Eigen::Vector3d::Zero()); }, {"point has 3 coordinates"});
}

// ---- flat arrays ----------------------------------------------------------------------------------

TEST(GaussianMixtureArrays, RoundTripsAndUsesCOrder) {
  std::mt19937_64 rng(announce_seed(47));
  const GaussianMixture mixture = random_mixture(3, 2, rng);
  const GaussianMixtureArrays arrays = flatten_mixture(mixture);
  ASSERT_EQ(arrays.components, 3);
  ASSERT_EQ(arrays.dimension, 2);
  ASSERT_EQ(arrays.means.size(), 6u);
  ASSERT_EQ(arrays.covariances.size(), 12u);
  // Layout: means[k·d + j], covariances[k·d·d + r·d + c]. Covariances are symmetric, so one
  // entry is made unique to show a transposed layout (flattening does not check definiteness).
  EXPECT_EQ(arrays.means[2 * 2 + 1], mixture.means[2](1));
  GaussianMixture marked = mixture;
  marked.covariances[1](0, 1) = 42.0;
  const GaussianMixtureArrays marked_arrays = flatten_mixture(marked);
  EXPECT_EQ(marked_arrays.covariances[1 * 4 + 0 * 2 + 1], 42.0);
  EXPECT_NE(marked_arrays.covariances[1 * 4 + 1 * 2 + 0], 42.0);
  const GaussianMixture back = unflatten_mixture(arrays);
  EXPECT_EQ(back.weights, mixture.weights);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(back.means[k], mixture.means[k]);
    EXPECT_EQ(back.covariances[k], mixture.covariances[k]);
  }
  GaussianMixtureArrays short_covariances = arrays;
  short_covariances.covariances.pop_back();
  expect_error<InputError>([&] { unflatten_mixture(short_covariances); }, {"K·d·d = 12"});
  GaussianMixture ragged = mixture;
  ragged.means[1] = Eigen::Vector3d::Zero();
  expect_error<InputError>([&] { flatten_mixture(ragged); }, {"component 1"});
}

// ---- bad input ------------------------------------------------------------------------------------

TEST(LatentPriorInput, RefusesBadEncoderOutputs) {
  MatrixRM means = MatrixRM::Constant(10, 2, 0.5);
  MatrixRM log_variances = MatrixRM::Constant(10, 2, -1.0);
  means(3, 0) = 1.0;
  expect_error<InputError>([&] { post1_prior(MatrixRM(0, 2), MatrixRM(0, 2)); }, {"no encoder outputs (n = 0)"});
  expect_error<InputError>([&] { postk_prior(MatrixRM(0, 2), MatrixRM(0, 2)); }, {"no encoder outputs (n = 0)"});
  expect_error<InputError>([&] { post1_prior(means, MatrixRM::Constant(10, 3, -1.0)); }, {"means are 10×2 but log-variances are 10×3"});
  expect_error<InputError>([&] { postk_prior(means, MatrixRM::Constant(9, 2, -1.0)); }, {"means are 10×2 but log-variances are 9×2"});
  MatrixRM nan_means = means;
  nan_means(4, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_error<InputError>([&] { post1_prior(nan_means, log_variances); }, {"mean of encoder output 4, latent dimension 1 is not finite"});
  MatrixRM nan_log_variances = log_variances;
  nan_log_variances(7, 0) = std::numeric_limits<double>::quiet_NaN();
  expect_error<InputError>([&] { postk_prior(means, nan_log_variances); }, {"log-variance of encoder output 7, latent dimension 0 is not finite"});
  MatrixRM huge = log_variances;
  huge(2, 1) = 1000.0;
  expect_error<InputError>([&] { post1_prior(means, huge); }, {"overflows exp()"});
  expect_error<InputError>([&] { postk_prior(means, log_variances, 0); }, {"K = 0 components requested, expected K ≥ 1"});
  expect_error<InputError>([&] { postk_prior(means, log_variances, -3); }, {"K = -3"});
  expect_error<InputError>([&] { postk_prior(means, log_variances, 3, 1, 0); }, {"max_iterations = 0"});
  expect_error<InputError>([&] { isotropic_prior(0); }, {"latent dimension 0"});
  // All outputs one point mass (same mean, σ² underflowing to 0): no Gaussian can describe them.
  expect_error<InputError>([&] { post1_prior(MatrixRM::Constant(4, 2, 1.0), MatrixRM::Constant(4, 2, -800.0)); },
                           {"no Gaussian prior can be formed"});
}

}  // namespace
}  // namespace cardiobo
