// Tests of include/cardiobo/inference/gp.hpp: the Matérn 5/2 kernel (hand-computed values), the log marginal
// likelihood and its gradient (central finite differences), the posterior for one and two points
// (closed form, Rasmussen & Williams 2006 eq. 2.25–2.26), the multi-start fit (brute-force grid
// search of the hyperparameters, coarse then refined), the bordered-Cholesky update (a full
// refactorisation), jitter escalation, the randomised Halton points, and refusal of bad input.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/gp.hpp"

namespace cardiobo {
namespace {

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();

std::uint64_t announce_seed(std::uint64_t seed) {
  std::printf("[ seed     ] %llu\n", static_cast<unsigned long long>(seed));
  return seed;
}

MatrixRM random_points(long n, long d, double low, double high, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(low, high);
  MatrixRM z(n, d);
  for (long i = 0; i < n; ++i) {
    for (long j = 0; j < d; ++j) z(i, j) = uniform(rng);
  }
  return z;
}

GpHyperparameters hyper(double s2, const Eigen::VectorXd& lengths, double noise) {
  return {std::log(s2), lengths.array().log().matrix(), std::log(noise)};
}

/// k(a, b) written out from docs/bayes-opt.md for the closed-form tests.
double kernel(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double s2, const Eigen::VectorXd& lengths) {
  const double r = ((a - b).array() / lengths.array()).matrix().norm();
  return s2 * (1.0 + std::sqrt(5.0) * r + 5.0 * r * r / 3.0) * std::exp(-std::sqrt(5.0) * r);
}

TEST(Matern52, MatchesHandComputedValues) {
  // (1 + √5 r + 5r²/3) e^(−√5 r), evaluated by hand in double precision (Python math):
  EXPECT_EQ(matern52(0.0), 1.0);
  EXPECT_NEAR(matern52(0.5), 0.8286491424181253, 4 * kEpsilon);
  EXPECT_NEAR(matern52(1.0), 0.5239941088318203, 4 * kEpsilon);
  EXPECT_NEAR(matern52(2.0), 0.13866021913850426, 4 * kEpsilon);
}

TEST(Matern52, GpPriorCovarianceUsesTheAnisotropicDistance) {
  // One observation far away (r ≈ 100: correlation e^−224 = 0) leaves the prior: variance s²·c².
  // A second query shows the anisotropy: r² = (Δ₁/ℓ₁)² + (Δ₂/ℓ₂)² with Δ = (0.6, −0.4), ℓ = (0.3, 2).
  const Eigen::Vector2d lengths(0.3, 2.0);
  const double s2 = 1.7;
  MatrixRM x(1, 2);
  x << 0.1, 0.2;
  const GaussianProcess gp(x, Eigen::VectorXd::Constant(1, 0.0), hyper(s2, lengths, 1e-6), {0.0, 1.0});
  const GpPrediction far = gp.predict(Eigen::Vector2d(30.1, 0.2));
  EXPECT_NEAR(far.variance, s2, 1e-12);
  const Eigen::Vector2d z(0.7, -0.2);
  const double r = std::sqrt(std::pow(0.6 / 0.3, 2) + std::pow(0.4 / 2.0, 2));
  const double k = s2 * matern52(r);
  EXPECT_NEAR(gp.predict(z).variance, s2 - k * k / (s2 + 1e-6), 1e-13);
}

TEST(GpLogLikelihood, GradientMatchesCentralFiniteDifferences) {
  std::mt19937_64 rng(announce_seed(20240611));
  const long n = 15, d = 3;
  const MatrixRM z = random_points(n, d, -2.0, 2.0, rng);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::VectorXd y(n);
  for (long i = 0; i < n; ++i) y(i) = std::sin(z(i, 0)) + 0.5 * z(i, 1) * z(i, 2) + 0.1 * gauss(rng);
  const Eigen::Vector3d lengths(0.7, 1.9, 0.4);
  const GpHyperparameters h = hyper(1.3, lengths, 2e-3);
  const GpLogLikelihood lml = gp_log_marginal_likelihood(z, y, h);
  ASSERT_EQ(lml.jitter, 0.0);
  // Central differences in log space with step 1e-5: truncation ~ h² |f'''| ≈ 1e-10, rounding
  // ~ ε |LML| / h ≈ 1e-10; 1e-6 relative leaves a wide margin for both.
  const Eigen::VectorXd theta = h.to_vector();
  for (long j = 0; j < theta.size(); ++j) {
    const double step = 1e-5;
    Eigen::VectorXd plus = theta, minus = theta;
    plus(j) += step;
    minus(j) -= step;
    const double fd = (gp_log_marginal_likelihood(z, y, GpHyperparameters::from_vector(plus)).value -
                       gp_log_marginal_likelihood(z, y, GpHyperparameters::from_vector(minus)).value) /
                      (2.0 * step);
    EXPECT_NEAR(lml.gradient(j), fd, 1e-6 * std::max(1.0, std::abs(fd))) << "θ_" << j;
  }
  // The GP object reports the same likelihood as the free function.
  const GaussianProcess gp(z, y, h, {0.0, 1.0});
  EXPECT_NEAR(gp.log_marginal_likelihood(), lml.value, 1e-12 * std::abs(lml.value));
}

TEST(GaussianProcess, OnePointPosteriorMatchesTheClosedForm) {
  // μ(z) = m + c k ỹ/(s² + σ²), σ²(z) = c² (s² − k²/(s² + σ²)), ỹ = (y − m)/c.
  const Eigen::Vector2d lengths(0.8, 1.5);
  const double s2 = 0.9, noise = 1e-3, m = 0.3, c = 2.0, y = 1.7;
  MatrixRM x(1, 2);
  x << 0.4, -0.3;
  const GaussianProcess gp(x, Eigen::VectorXd::Constant(1, y), hyper(s2, lengths, noise), {m, c});
  const Eigen::Vector2d z(-0.2, 0.5);
  const double k = kernel(z, x.row(0).transpose(), s2, lengths);
  const GpPrediction p = gp.predict(z);
  EXPECT_NEAR(p.mean, m + c * k * ((y - m) / c) / (s2 + noise), 1e-14);
  EXPECT_NEAR(p.variance, c * c * (s2 - k * k / (s2 + noise)), 1e-14);
}

TEST(GaussianProcess, TwoPointPosteriorMatchesTheClosedForm) {
  // K = [a b; b a] + σ²I inverted by hand: K⁻¹ = [a' −b; −b a']/(a'² − b²), a' = a + σ².
  const Eigen::Vector2d lengths(0.5, 0.9);
  const double s2 = 1.4, noise = 1e-2, m = -0.5, c = 0.7;
  MatrixRM x(2, 2);
  x << 0.1, 0.2, 0.6, -0.1;
  const Eigen::Vector2d y(0.8, -1.1);
  const GaussianProcess gp(x, y, hyper(s2, lengths, noise), {m, c});
  const Eigen::Vector2d z(0.3, 0.4);
  const double a = s2 + noise;
  const double b = kernel(x.row(0).transpose(), x.row(1).transpose(), s2, lengths);
  const double det = a * a - b * b;
  const double k1 = kernel(z, x.row(0).transpose(), s2, lengths), k2 = kernel(z, x.row(1).transpose(), s2, lengths);
  const double y1 = (y(0) - m) / c, y2 = (y(1) - m) / c;
  const double mean = m + c * (k1 * (a * y1 - b * y2) + k2 * (-b * y1 + a * y2)) / det;
  const double variance = c * c * (s2 - (k1 * (a * k1 - b * k2) + k2 * (-b * k1 + a * k2)) / det);
  const GpPrediction p = gp.predict(z);
  EXPECT_NEAR(p.mean, mean, 1e-13);
  EXPECT_NEAR(p.variance, variance, 1e-13);
}

TEST(GaussianProcess, PredictionGradientsMatchFiniteDifferences) {
  std::mt19937_64 rng(announce_seed(77));
  const long n = 12, d = 3;
  const MatrixRM z = random_points(n, d, 0.0, 1.0, rng);
  Eigen::VectorXd y(n);
  for (long i = 0; i < n; ++i) y(i) = std::cos(3.0 * z(i, 0)) + z(i, 1) - z(i, 2) * z(i, 2);
  const GaussianProcess gp(z, y, hyper(1.1, Eigen::Vector3d(0.3, 0.5, 0.8), 1e-4));
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd point = random_points(1, d, 0.0, 1.0, rng).row(0).transpose();
    const GpPredictionGradient g = gp.predict_with_gradient(point);
    const GpPrediction p = gp.predict(point);
    EXPECT_NEAR(g.mean, p.mean, 1e-13);
    EXPECT_NEAR(g.variance, p.variance, 1e-13);
    // Central differences, step 1e-6 of a length scale ≥ 0.3: error ≲ 1e-9 relative.
    for (long j = 0; j < d; ++j) {
      const double step = 1e-6;
      Eigen::VectorXd plus = point, minus = point;
      plus(j) += step;
      minus(j) -= step;
      const GpPrediction pp = gp.predict(plus), pm = gp.predict(minus);
      EXPECT_NEAR(g.mean_gradient(j), (pp.mean - pm.mean) / (2 * step), 1e-6 * std::max(1.0, std::abs(g.mean_gradient(j))));
      EXPECT_NEAR(g.variance_gradient(j), (pp.variance - pm.variance) / (2 * step),
                  1e-6 * std::max(1.0, std::abs(g.variance_gradient(j))));
    }
  }
  // predict_many agrees with predict row by row.
  const MatrixRM many = random_points(7, d, 0.0, 1.0, rng);
  Eigen::VectorXd means, variances;
  gp.predict_many(many, means, variances);
  for (long i = 0; i < many.rows(); ++i) {
    const GpPrediction p = gp.predict(many.row(i).transpose());
    EXPECT_NEAR(means(i), p.mean, 1e-13);
    EXPECT_NEAR(variances(i), p.variance, 1e-13);
  }
}

/// Brute-force maximum of the LML over the bounds box in log space: a 25³ grid, then four
/// rounds of a 9³ grid over ±2 spacings around the best so far (spacing shrinks by 9/4 each round).
std::pair<Eigen::VectorXd, double> grid_search(const MatrixRM& z, const Eigen::VectorXd& y,
                                               const GpHyperparameterBounds& bounds) {
  const Eigen::VectorXd lower = bounds.lower_log(), upper = bounds.upper_log();
  Eigen::VectorXd best = 0.5 * (lower + upper);
  double best_value = -std::numeric_limits<double>::infinity();
  Eigen::VectorXd centre = best;
  Eigen::VectorXd half_width = 0.5 * (upper - lower);
  int points = 25;
  for (int round = 0; round < 5; ++round) {
    for (int a = 0; a < points; ++a) {
      for (int b = 0; b < points; ++b) {
        for (int c = 0; c < points; ++c) {
          Eigen::Vector3d theta;
          const int idx[3] = {a, b, c};
          for (int k = 0; k < 3; ++k) {
            theta(k) = centre(k) - half_width(k) + 2.0 * half_width(k) * idx[k] / (points - 1);
            theta(k) = std::min(std::max(theta(k), lower(k)), upper(k));
          }
          const double value = gp_log_marginal_likelihood(z, y, GpHyperparameters::from_vector(theta)).value;
          if (value > best_value) {
            best_value = value;
            best = theta;
          }
        }
      }
    }
    const Eigen::VectorXd spacing = 2.0 * half_width / (points - 1);
    centre = best;
    half_width = 2.0 * spacing;
    points = 9;
  }
  return {best, best_value};
}

TEST(GpFit, MatchesABruteForceGridSearchOfTheHyperparameters) {
  std::mt19937_64 rng(announce_seed(31415));
  const long n = 12;
  const MatrixRM z = random_points(n, 1, 0.0, 1.0, rng);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Eigen::VectorXd y(n);
  for (long i = 0; i < n; ++i) y(i) = std::sin(6.0 * z(i, 0)) + 0.5 * z(i, 0) + 0.05 * gauss(rng);
  const SearchBox box = SearchBox::cube(1, 0.0, 1.0);
  GpFitOptions options;
  options.bounds = default_hyperparameter_bounds(box);
  options.default_start = default_hyperparameters(box);
  options.seed = 5;
  const GpFit fit = fit_gaussian_process(z, y, options);
  const GpStandardisation standard = GpStandardisation::of(y);
  const Eigen::VectorXd y_std = (y.array() - standard.mean) / standard.scale;
  const auto [grid_theta, grid_value] = grid_search(z, y_std, options.bounds);
  std::printf("[ fit      ] LML %.10f at θ = (%.5f %.5f %.5f); grid %.10f at (%.5f %.5f %.5f); %ld evaluations\n",
              fit.log_marginal_likelihood, fit.gp.hyperparameters().to_vector()(0),
              fit.gp.hyperparameters().to_vector()(1), fit.gp.hyperparameters().to_vector()(2), grid_value,
              grid_theta(0), grid_theta(1), grid_theta(2), fit.evaluations);
  // The final grid spacing is ~0.003 in log units, so the grid maximum is within ~1e-5 of the true
  // one (quadratic loss near a smooth maximum); L-BFGS-B must be at least as good, within that.
  EXPECT_GE(fit.log_marginal_likelihood, grid_value - 1e-5);
  EXPECT_NEAR(fit.log_marginal_likelihood, fit.gp.log_marginal_likelihood(), 1e-9);
  // Predictions at the two optima: an LML gap ≤ 1e-5 allows θ to differ by ~√(2e-5/curvature) ~ 1e-2
  // in flat directions, which moves the mean by a small fraction of the output scale.
  const GaussianProcess grid_gp(z, y, GpHyperparameters::from_vector(grid_theta));
  for (double t : {0.05, 0.33, 0.5, 0.71, 0.97}) {
    const Eigen::VectorXd q = Eigen::VectorXd::Constant(1, t);
    const GpPrediction a = fit.gp.predict(q), b = grid_gp.predict(q);
    EXPECT_NEAR(a.mean, b.mean, 1e-2 * standard.scale) << "z = " << t;
    EXPECT_NEAR(std::sqrt(a.variance), std::sqrt(b.variance), 1e-2 * standard.scale) << "z = " << t;
  }
}

TEST(GpFit, IsDeterministicAndUsesEveryStart) {
  std::mt19937_64 rng(announce_seed(99));
  const MatrixRM z = random_points(20, 2, -4.0, 4.0, rng);
  Eigen::VectorXd y(20);
  for (long i = 0; i < 20; ++i) y(i) = -(z(i, 0) - 1.0) * (z(i, 0) - 1.0) - 0.3 * std::sin(2.0 * z(i, 1));
  const SearchBox box = SearchBox::cube(2, -4.0, 4.0);
  GpFitOptions options;
  options.bounds = default_hyperparameter_bounds(box);
  options.default_start = default_hyperparameters(box);
  options.quasi_random_starts = 3;
  options.seed = 11;
  const GpFit a = fit_gaussian_process(z, y, options);
  const GpFit b = fit_gaussian_process(z, y, options);
  EXPECT_EQ(a.starts, 4);
  EXPECT_EQ(a.gp.hyperparameters().to_vector(), b.gp.hyperparameters().to_vector());
  // A warm start from the optimum stays there.
  GpFitOptions warm = options;
  warm.previous = a.gp.hyperparameters();
  warm.default_start.reset();
  warm.quasi_random_starts = 0;
  const GpFit c = fit_gaussian_process(z, y, warm);
  EXPECT_EQ(c.starts, 1);
  EXPECT_GE(c.log_marginal_likelihood, a.log_marginal_likelihood - 1e-9);
}

TEST(GpFit, MultiStartIsNeverWorseThanTheWarmStartAlone) {
  // Issue 19's lever 1 refits from many starts after every observation; BO's default refits from
  // the last optimum alone in between. On the same data the multi-start fit (which includes the
  // warm start) must reach at least the warm start's likelihood, wherever that start lies.
  std::mt19937_64 rng(announce_seed(1919));
  const SearchBox box = SearchBox::cube(3, -4.0, 4.0);
  const GpHyperparameterBounds bounds = default_hyperparameter_bounds(box);
  long strictly_better = 0;
  for (int trial = 0; trial < 8; ++trial) {
    const MatrixRM z = random_points(25, 3, -4.0, 4.0, rng);
    Eigen::VectorXd y(25);
    for (long i = 0; i < 25; ++i) y(i) = -z.row(i).squaredNorm() + 2.0 * std::sin(1.7 * z(i, 1)) * std::cos(z(i, 2));
    // A warm start anywhere in the log-bounds box, as a stale optimum of fewer points would be.
    const Eigen::VectorXd lower = bounds.lower_log(), upper = bounds.upper_log();
    Eigen::VectorXd start(lower.size());
    for (long j = 0; j < start.size(); ++j) start(j) = std::uniform_real_distribution<double>(lower(j), upper(j))(rng);
    GpFitOptions warm;
    warm.bounds = bounds;
    warm.previous = GpHyperparameters::from_vector(start);
    warm.quasi_random_starts = 0;
    GpFitOptions multi = warm;
    multi.default_start = default_hyperparameters(box);
    multi.quasi_random_starts = 20;
    multi.seed = static_cast<std::uint64_t>(trial);
    const GpFit a = fit_gaussian_process(z, y, warm), b = fit_gaussian_process(z, y, multi);
    EXPECT_GE(b.log_marginal_likelihood, a.log_marginal_likelihood - 1e-9) << "trial " << trial;
    EXPECT_EQ(b.starts, 22);
    strictly_better += b.log_marginal_likelihood > a.log_marginal_likelihood + 1e-3 ? 1 : 0;
  }
  // Random warm starts are poor ones: the extra starts must matter somewhere, or this tests nothing.
  EXPECT_GT(strictly_better, 0);
}

TEST(GaussianProcess, RankOneUpdateEqualsAFullRefactorisation) {
  std::mt19937_64 rng(announce_seed(4242));
  const long d = 3;
  const MatrixRM z = random_points(13, d, -1.0, 1.0, rng);
  Eigen::VectorXd y(13);
  for (long i = 0; i < 13; ++i) y(i) = z(i, 0) * z(i, 1) + std::exp(-z(i, 2));
  const GpHyperparameters h = hyper(1.2, Eigen::Vector3d(0.6, 0.9, 1.4), 1e-5);
  const GpStandardisation standard = GpStandardisation::of(y.head(10));
  GaussianProcess updated(z.topRows(10), y.head(10), h, standard);
  for (long i = 10; i < 13; ++i) updated.add_point(z.row(i).transpose(), y(i));
  const GaussianProcess full(z, y, h, standard);
  ASSERT_EQ(updated.size(), 13);
  // Both are backward-stable factorisations of the same K (condition ≲ 1e6 here), so they agree to
  // ~cond·ε ≈ 1e-10 relative.
  EXPECT_NEAR(updated.log_marginal_likelihood(), full.log_marginal_likelihood(), 1e-9 * std::abs(full.log_marginal_likelihood()));
  for (int trial = 0; trial < 6; ++trial) {
    const Eigen::VectorXd q = random_points(1, d, -1.0, 1.0, rng).row(0).transpose();
    const GpPredictionGradient a = updated.predict_with_gradient(q), b = full.predict_with_gradient(q);
    EXPECT_NEAR(a.mean, b.mean, 1e-9);
    EXPECT_NEAR(a.variance, b.variance, 1e-9);
    EXPECT_LE((a.mean_gradient - b.mean_gradient).norm(), 1e-8);
    EXPECT_LE((a.variance_gradient - b.variance_gradient).norm(), 1e-8);
  }
}

TEST(GaussianProcess, JitterEscalatesWhenTheKernelMatrixIsSingular) {
  // Three copies of one point with σ_n² = e^−700 ≈ 1e−304: K = s²·11ᵀ exactly in double, so the
  // second pivot is exactly 0 and Cholesky fails; the first jitter, 1e-10 of the diagonal, is enough.
  MatrixRM z(3, 2);
  z << 0.5, 0.5, 0.5, 0.5, 0.5, 0.5;
  GpHyperparameters h = hyper(2.0, Eigen::Vector2d(0.3, 0.3), 1.0);
  h.log_noise_variance = -700.0;
  const GaussianProcess gp(z, Eigen::Vector3d(1.0, 1.0, 1.0), h, {0.0, 1.0});
  EXPECT_NEAR(gp.jitter(), 1e-10 * 2.0, 1e-24);
  const GpPrediction p = gp.predict(Eigen::Vector2d(0.5, 0.5));
  EXPECT_NEAR(p.mean, 1.0, 1e-6);
  EXPECT_TRUE(std::isfinite(p.variance));
  // A well-posed matrix needs none.
  MatrixRM distinct(2, 2);
  distinct << 0.1, 0.2, 0.8, 0.9;
  EXPECT_EQ(GaussianProcess(distinct, Eigen::Vector2d(0.0, 1.0), hyper(1.0, Eigen::Vector2d(0.3, 0.3), 1e-6)).jitter(), 0.0);
  // The bordered update of a noise-free duplicate has a zero pivot and falls back to the jittered refactorisation.
  GpHyperparameters noiseless = hyper(1.0, Eigen::Vector2d(0.3, 0.3), 1.0);
  noiseless.log_noise_variance = -700.0;
  GaussianProcess grown(distinct, Eigen::Vector2d(0.0, 1.0), noiseless, {0.0, 1.0});
  EXPECT_EQ(grown.jitter(), 0.0);
  grown.add_point(Eigen::Vector2d(0.1, 0.2), 0.0);
  EXPECT_GT(grown.jitter(), 0.0);
  EXPECT_NEAR(grown.predict(Eigen::Vector2d(0.1, 0.2)).mean, 0.0, 1e-6);
}

TEST(HaltonPoints, AreDeterministicUniformAndSeedDependent) {
  const MatrixRM a = halton_points(1000, 2, 7, 3);
  EXPECT_EQ(a, halton_points(1000, 2, 7, 3));
  EXPECT_NE(a, halton_points(1000, 2, 8, 3));
  EXPECT_NE(a, halton_points(1000, 2, 7, 4));
  EXPECT_GE(a.minCoeff(), 0.0);
  EXPECT_LT(a.maxCoeff(), 1.0);
  // A low-discrepancy set puts 10 ± a few points into each of 100 equal cells; i.i.d. uniform
  // points would give 10 ± 3 (Poisson) with some cells at 0–2 or 18+.
  int cells[10][10] = {};
  for (long i = 0; i < a.rows(); ++i) ++cells[static_cast<int>(a(i, 0) * 10)][static_cast<int>(a(i, 1) * 10)];
  for (auto& row : cells) {
    for (int count : row) {
      EXPECT_GE(count, 6);
      EXPECT_LE(count, 14);
    }
  }
  const MatrixRM box_points = scale_to_box(halton_points(50, 3, 1, 0), SearchBox::cube(3, -4.0, 4.0));
  EXPECT_GE(box_points.minCoeff(), -4.0);
  EXPECT_LT(box_points.maxCoeff(), 4.0);
  EXPECT_THROW(halton_points(5, 33, 0, 0), InputError);
}

TEST(GaussianProcessInput, RefusesBadInput) {
  MatrixRM z(2, 2);
  z << 0.0, 0.0, 1.0, 1.0;
  const GpHyperparameters h = hyper(1.0, Eigen::Vector2d(0.5, 0.5), 1e-4);
  EXPECT_THROW(GaussianProcess(z, Eigen::Vector2d(0.0, std::nan("")), h), InputError);
  EXPECT_THROW(GaussianProcess(z, Eigen::Vector3d(0.0, 1.0, 2.0), h), InputError);
  EXPECT_THROW(GaussianProcess(z, Eigen::Vector2d(0.0, 1.0), hyper(1.0, Eigen::Vector3d(1, 1, 1), 1e-4)), InputError);
  EXPECT_THROW(GaussianProcess(MatrixRM(0, 2), Eigen::VectorXd(0), h), InputError);
  const GaussianProcess gp(z, Eigen::Vector2d(0.0, 1.0), h);
  EXPECT_THROW(gp.predict(Eigen::Vector3d(0, 0, 0)), InputError);
  EXPECT_THROW(GaussianProcess(gp).add_point(Eigen::Vector2d(0.2, 0.3), std::nan("")), InputError);
  try {
    GaussianProcess(z, Eigen::Vector2d(std::nan(""), 1.0), h);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
  }
  GpFitOptions options;
  options.bounds = default_hyperparameter_bounds(SearchBox::cube(3, 0.0, 1.0));
  options.default_start = default_hyperparameters(SearchBox::cube(3, 0.0, 1.0));
  EXPECT_THROW(fit_gaussian_process(z, Eigen::Vector2d(0.0, 1.0), options), InputError);
}

}  // namespace
}  // namespace cardiobo
