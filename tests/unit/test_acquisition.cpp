// Tests of include/cardiobo/inference/acquisition.hpp: EI against its closed form (hand value) and Monte
// Carlo; log-EI against log(EI) where EI is representable, finite and monotone in the mean where
// EI underflows; log h' against finite differences; the target τ(z) = f⁺ + ε(z) of every variant
// against the direct formula of the paper (§3.2); ∇ log EI against finite differences; the
// maximiser against a dense grid; refusal of bad input.

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>

#include "cardiobo/inference/acquisition.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/gp.hpp"
#include "cardiobo/learning/latent_prior.hpp"

namespace cardiobo {
namespace {

std::uint64_t announce_seed(std::uint64_t seed) {
  std::printf("[ seed     ] %llu\n", static_cast<unsigned long long>(seed));
  return seed;
}

/// A GP on 10 points of a smooth 2-D function in [−4, 4]², with fixed hyperparameters.
GaussianProcess test_gp(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(-4.0, 4.0);
  MatrixRM z(10, 2);
  Eigen::VectorXd y(10);
  for (long i = 0; i < 10; ++i) {
    z(i, 0) = uniform(rng);
    z(i, 1) = uniform(rng);
    y(i) = -5.0 - (z(i, 0) - 1.0) * (z(i, 0) - 1.0) - 0.5 * (z(i, 1) + 0.5) * (z(i, 1) + 0.5);
  }
  GpHyperparameters h{std::log(1.5), Eigen::Vector2d(std::log(2.0), std::log(3.0)), std::log(1e-5)};
  return GaussianProcess(z, y, h);
}

GaussianMixture two_component_mixture() {
  GaussianMixture m;
  m.weights = {0.3, 0.7};
  m.means = {Eigen::Vector2d(0.5, -1.0), Eigen::Vector2d(-1.5, 2.0)};
  Eigen::Matrix2d a, b;
  a << 0.8, 0.3, 0.3, 0.5;
  b << 2.0, -0.4, -0.4, 1.2;
  m.covariances = {a, b};
  return m;
}

TEST(ExpectedImprovement, MatchesHandValueAndMonteCarlo) {
  // μ − τ = σ = 1: u = 1, EI = Φ(1) + φ(1) = 0.841344746068543 + 0.241970724519143.
  EXPECT_NEAR(expected_improvement(1.0, 1.0, 0.0), 1.0833154705876864, 1e-15);
  std::mt19937_64 rng(announce_seed(2718));
  std::normal_distribution<double> gauss(0.0, 1.0);
  const long samples = 1'000'000;
  for (const auto& [mean, sd, target] : {std::tuple{0.3, 0.5, 0.8}, std::tuple{-2.0, 1.5, -1.0}, std::tuple{2.0, 0.2, 1.5}}) {
    double sum = 0.0, sum2 = 0.0;
    for (long i = 0; i < samples; ++i) {
      const double improvement = std::max(mean + sd * gauss(rng) - target, 0.0);
      sum += improvement;
      sum2 += improvement * improvement;
    }
    const double mc = sum / samples;
    const double standard_error = std::sqrt((sum2 / samples - mc * mc) / samples);
    // Five standard errors: a false failure has probability < 1e-6.
    EXPECT_NEAR(expected_improvement(mean, sd, target), mc, 5.0 * standard_error)
        << "μ = " << mean << ", σ = " << sd << ", τ = " << target;
  }
}

/// log EI by the direct formula in x87 extended precision (ε = 1.1e-19): its cancellation error
/// ε·u⁴/2 stays below 1e-13 down to u = −37, two decades better than any double evaluation.
double reference_log_ei(double mean, double sd, double target) {
  const long double u = (static_cast<long double>(mean) - target) / sd;
  const long double pdf = std::exp(-0.5L * u * u) / std::sqrt(2.0L * 3.14159265358979323846264338L);
  const long double cdf = 0.5L * std::erfc(-u / std::sqrt(2.0L));
  return static_cast<double>(std::log(static_cast<long double>(sd) * (pdf + u * cdf)));
}

TEST(LogExpectedImprovement, EqualsLogEiWhereEiIsRepresentable) {
  // Down to u = −37, EI is a normal double (≈ 1e-301). Both sides carry ≲ 6e-13 relative error
  // (docs of log_h; the reference above), so the logs agree to 2e-12 absolute.
  for (double u = -37.0; u <= 8.0; u += 0.125) {
    const double sd = 0.7, target = 1.3, mean = target + u * sd;
    const double ei = expected_improvement(mean, sd, target);
    ASSERT_GT(ei, std::numeric_limits<double>::min()) << "u = " << u;
    EXPECT_NEAR(log_expected_improvement(mean, sd, target), reference_log_ei(mean, sd, target), 2e-12) << "u = " << u;
    // The double closed form is as good where it does not cancel much (relative ε·u⁴/2 + a few ε).
    if (u > -5.0) EXPECT_NEAR(std::log(ei), reference_log_ei(mean, sd, target), 1e-13) << "u = " << u;
  }
  // The two branches of log h meet at u = −10.
  EXPECT_NEAR(log_h(std::nextafter(-10.0, 0.0)), log_h(-10.0), 2e-12);
  EXPECT_NEAR(log_h_derivative(std::nextafter(-10.0, 0.0)), log_h_derivative(-10.0), 2e-11);
}

TEST(LogExpectedImprovement, IsFiniteAndMonotoneInTheMeanWhereEiUnderflows) {
  const double sd = 0.01, target = 0.0;
  EXPECT_EQ(expected_improvement(target - 40.0 * sd, sd, target), 0.0);  // the case log-EI exists for
  double previous = -std::numeric_limits<double>::infinity();
  for (double u = -1e100; u < -38.0; u = u / 1.5) {
    const double value = log_expected_improvement(target + u * sd, sd, target);
    ASSERT_TRUE(std::isfinite(value)) << "u = " << u;
    EXPECT_GT(value, previous) << "u = " << u;
    previous = value;
  }
  // Leading behaviour −u²/2 − ½log 2π − 2 log|u| + log σ (Mills-ratio asymptotics).
  const double u = -1e3;
  EXPECT_NEAR(log_expected_improvement(target + u * sd, sd, target),
              -0.5 * u * u - 0.5 * std::log(2.0 * M_PI) - 2.0 * std::log(1e3) + std::log(sd), 1e-5);
}

TEST(LogExpectedImprovement, DerivativeMatchesFiniteDifferences) {
  // d log h/du = Φ(u)/h(u); central differences with a relative step 1e-6: error ~ 1e-8 relative.
  for (double u : {-300.0, -40.0, -10.5, -9.5, -5.0, -2.0, -0.3, 0.0, 0.7, 3.0, 9.0}) {
    const double step = 1e-6 * std::max(1.0, std::abs(u));
    const double fd = (log_h(u + step) - log_h(u - step)) / (2.0 * step);
    EXPECT_NEAR(log_h_derivative(u), fd, 1e-6 * std::max(1.0, std::abs(fd))) << "u = " << u;
  }
}

TEST(ExpectedImprovement, TargetMatchesTheDirectFormulaForEveryVariant) {
  std::mt19937_64 rng(announce_seed(1618));
  const GaussianProcess gp = test_gp(rng);
  const double incumbent = gp.values().maxCoeff();
  ASSERT_LT(incumbent, 0.0);
  const GaussianMixture mixture = two_component_mixture();
  GaussianMixture single;
  single.weights = {1.0};
  single.means = {mixture.means[1]};
  single.covariances = {mixture.covariances[1]};
  // ε(z) = −f⁺ Σ_i w_i (z − μ_i)ᵀ Σ_i⁻¹ (z − μ_i) with explicit inverses (paper §3.2).
  const auto direct = [&](const GaussianMixture& m, const Eigen::VectorXd& z) {
    double sum = 0.0;
    for (size_t i = 0; i < m.weights.size(); ++i) {
      const Eigen::VectorXd r = z - m.means[i];
      sum += m.weights[i] * r.dot(m.covariances[i].inverse() * r);
    }
    return -incumbent * sum;
  };
  AcquisitionOptions ei, iso, post1, postk;
  ei.xi = 1e-3;
  iso.kind = AcquisitionKind::EiIsotropic;
  post1.kind = AcquisitionKind::EiPost1;
  post1.prior = std::make_shared<const GaussianMixtureDensity>(single);
  postk.kind = AcquisitionKind::EiPostK;
  postk.prior = std::make_shared<const GaussianMixtureDensity>(mixture);
  std::uniform_real_distribution<double> uniform(-4.0, 4.0);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector2d z(uniform(rng), uniform(rng));
    // ξ|f⁺|, the authors' τ = f⁺(1 − ξ) for f⁺ < 0.
    EXPECT_NEAR(ExpectedImprovement(gp, incumbent, ei).target(z), incumbent * (1.0 - 1e-3), 1e-14 * std::abs(incumbent));
    EXPECT_NEAR(ExpectedImprovement(gp, incumbent, iso).target(z) - incumbent, -incumbent * z.squaredNorm(),
                1e-12 * std::abs(incumbent) * (1.0 + z.squaredNorm()));
    const double e1 = direct(single, z), ek = direct(mixture, z);
    EXPECT_NEAR(ExpectedImprovement(gp, incumbent, post1).target(z) - incumbent, e1, 1e-12 * std::abs(e1) + 1e-13);
    EXPECT_NEAR(ExpectedImprovement(gp, incumbent, postk).target(z) - incumbent, ek, 1e-12 * std::abs(ek) + 1e-13);
  }
}

TEST(ExpectedImprovement, LogGradientMatchesFiniteDifferencesForEveryVariant) {
  std::mt19937_64 rng(announce_seed(5772));
  const GaussianProcess gp = test_gp(rng);
  const double incumbent = gp.values().maxCoeff();
  AcquisitionOptions options[4];
  options[1].kind = AcquisitionKind::EiIsotropic;
  options[2].kind = AcquisitionKind::EiPost1;
  GaussianMixture single = two_component_mixture();
  single.weights = {1.0};
  single.means.resize(1);
  single.covariances.resize(1);
  options[2].prior = std::make_shared<const GaussianMixtureDensity>(single);
  options[3].kind = AcquisitionKind::EiPostK;
  options[3].prior = std::make_shared<const GaussianMixtureDensity>(two_component_mixture());
  std::uniform_real_distribution<double> uniform(-4.0, 4.0);
  for (const AcquisitionOptions& o : options) {
    const ExpectedImprovement acquisition(gp, incumbent, o);
    for (int trial = 0; trial < 6; ++trial) {
      const Eigen::Vector2d z(uniform(rng), uniform(rng));
      Eigen::VectorXd gradient;
      const double value = acquisition.log_value(z, gradient);
      EXPECT_NEAR(value, acquisition.log_value(z), 1e-12 * std::max(1.0, std::abs(value)));
      // Central differences, step 1e-6 against length scales ≥ 2: truncation ~ 1e-12·|f'''|.
      for (long j = 0; j < 2; ++j) {
        const double step = 1e-6;
        Eigen::Vector2d plus = z, minus = z;
        plus(j) += step;
        minus(j) -= step;
        const double fd = (acquisition.log_value(plus) - acquisition.log_value(minus)) / (2.0 * step);
        EXPECT_NEAR(gradient(j), fd, 1e-5 * std::max(1.0, std::abs(fd)))
            << acquisition_kind_name(o.kind) << " at (" << z.transpose() << "), log EI = " << value;
      }
    }
  }
}

TEST(MaximiseAcquisition, FindsTheGridMaximumAndAvoidsDuplicates) {
  std::mt19937_64 rng(announce_seed(1414));
  const GaussianProcess gp = test_gp(rng);
  const SearchBox box = SearchBox::cube(2, -4.0, 4.0);
  AcquisitionOptions options;
  const ExpectedImprovement acquisition(gp, gp.values().maxCoeff(), options);
  const AcquisitionMaximum best = maximise_acquisition(acquisition, box, gp.points(), options, 3, 0);
  // A 401² grid (spacing 0.02) around the smooth EI surface; the refined maximum must be at
  // least as good, up to the grid's own resolution error (≪ 1e-3 in log EI).
  double grid_best = -std::numeric_limits<double>::infinity();
  MatrixRM grid(401 * 401, 2);
  for (int a = 0; a <= 400; ++a) {
    for (int b = 0; b <= 400; ++b) grid.row(a * 401 + b) << -4.0 + 0.02 * a, -4.0 + 0.02 * b;
  }
  grid_best = acquisition.log_values(grid).maxCoeff();
  std::printf("[ maximum  ] log EI %.8f at (%.5f, %.5f), grid %.8f, %ld evaluations\n", best.log_value, best.point(0),
              best.point(1), grid_best, best.evaluations);
  EXPECT_GE(best.log_value, grid_best - 1e-6);
  EXPECT_TRUE(best.refined);
  EXPECT_TRUE((best.point.array() >= -4.0).all() && (best.point.array() <= 4.0).all());
  // Avoiding the maximiser itself moves the answer by more than the duplicate tolerance.
  MatrixRM avoid = gp.points();
  avoid.conservativeResize(avoid.rows() + 1, 2);
  avoid.row(avoid.rows() - 1) = best.point.transpose();
  const AcquisitionMaximum other = maximise_acquisition(acquisition, box, avoid, options, 3, 0);
  EXPECT_GT(((other.point - best.point) / 8.0).cwiseAbs().maxCoeff(), options.duplicate_tolerance);
  // Determinism per (seed, stream).
  EXPECT_EQ(maximise_acquisition(acquisition, box, gp.points(), options, 3, 0).point, best.point);
}

TEST(ExpectedImprovementInput, RefusesBadInput) {
  std::mt19937_64 rng(announce_seed(3));
  const GaussianProcess gp = test_gp(rng);
  AcquisitionOptions post1;
  post1.kind = AcquisitionKind::EiPost1;
  EXPECT_THROW(ExpectedImprovement(gp, -1.0, post1), InputError);  // no prior
  post1.prior = std::make_shared<const GaussianMixtureDensity>(isotropic_prior(3));
  EXPECT_THROW(ExpectedImprovement(gp, -1.0, post1), InputError);  // prior of another dimension
  EXPECT_THROW(ExpectedImprovement(gp, std::nan(""), AcquisitionOptions{}), InputError);
  const ExpectedImprovement acquisition(gp, -1.0, AcquisitionOptions{});
  EXPECT_THROW(maximise_acquisition(acquisition, SearchBox::cube(3, -4, 4), gp.points(), AcquisitionOptions{}, 0, 0), InputError);
  EXPECT_THROW(parse_acquisition_kind("ucb"), InputError);
  EXPECT_EQ(parse_acquisition_kind("ei-postK"), AcquisitionKind::EiPostK);
  EXPECT_EQ(acquisition_kind_name(AcquisitionKind::EiIsotropic), "ei-iso");
}

}  // namespace
}  // namespace cardiobo
