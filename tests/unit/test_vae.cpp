// The VAE's maths and its CPU engine (docs/vae.md): the counter-based noise against the
// Random123 known answers and the normal law's moments, the loss terms against their closed and
// naive forms, every parameter's gradient against finite differences, Adam against a hand
// computation, the factory's device policy and the training split. What every engine must do
// (training steps, evaluate and encode, bad input, resuming) is tests/backend/test_vae_backends.cpp.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/metrics.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/learning/vae.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

// ---- counter-based generator --------------------------------------------------------------------

TEST(CounterRng, PhiloxMatchesRandom123KnownAnswers) {
  // Random123 tests/kat_vectors, "philox4x32 10": counter[4] key[2] → output[4].
  struct Case {
    PhiloxBlock counter;
    std::uint32_t key0, key1;
    std::uint32_t expected[4];
  };
  const Case cases[] = {
      {{{0, 0, 0, 0}}, 0, 0, {0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}},
      {{{0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}}, 0xffffffff, 0xffffffff,
       {0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}},
      {{{0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}}, 0xa4093822, 0x299f31d0,
       {0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}},
  };
  for (const Case& c : cases) {
    const PhiloxBlock out = philox4x32_10(c.counter, c.key0, c.key1);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(out.word[k], c.expected[k]) << "word " << k;
  }
}

TEST(CounterRng, NormalsHaveUnitMomentsAndUncorrelatedNeighbours) {
  // n draws over a grid of (stream, sample, component). Sample mean ~ N(0, 1/n), sample variance
  // ~ N(1, 2/n), a lag-one correlation ~ N(0, 1/n), the fraction beyond ±2 ~ N(p, p(1−p)/n)
  // with p = 0.0455: each is allowed 5 standard errors (a false alarm once in ~10⁶ runs).
  const std::uint64_t seed = 20240607;  // printed seed
  const long streams = 40, samples = 1000, components = 5, n = streams * samples * components;
  std::vector<double> value(static_cast<size_t>(n));
  auto at = [&](long s, long i, long j) -> double& {
    return value[static_cast<size_t>((s * samples + i) * components + j)];
  };
  for (long s = 0; s < streams; ++s)
    for (long i = 0; i < samples; ++i)
      for (long j = 0; j < components; ++j)
        at(s, i, j) = counter_normal(seed, static_cast<std::uint64_t>(s), static_cast<std::uint32_t>(i),
                                     static_cast<std::uint32_t>(j));
  double sum = 0.0, sum2 = 0.0, beyond = 0.0;
  for (double v : value) sum += v, sum2 += v * v, beyond += std::abs(v) > 2.0;
  const double mean = sum / n, variance = sum2 / n - mean * mean;
  EXPECT_LT(std::abs(mean), 5.0 / std::sqrt(n)) << "seed " << seed;
  EXPECT_LT(std::abs(variance - 1.0), 5.0 * std::sqrt(2.0 / n));
  const double p = std::erfc(2.0 / std::sqrt(2.0));
  EXPECT_LT(std::abs(beyond / n - p), 5.0 * std::sqrt(p * (1 - p) / n));
  // Neighbours along each index of the counter: component j+1, sample i+1, stream s+1.
  auto correlation = [&](long ds, long di, long dj) {
    double c = 0.0;
    long count = 0;
    for (long s = 0; s + ds < streams; ++s)
      for (long i = 0; i + di < samples; ++i)
        for (long j = 0; j + dj < components; ++j, ++count) c += at(s, i, j) * at(s + ds, i + di, j + dj);
    return std::make_pair(c / count, count);
  };
  for (auto [ds, di, dj] : {std::tuple{0L, 0L, 1L}, std::tuple{0L, 1L, 0L}, std::tuple{1L, 0L, 0L}}) {
    const auto [c, count] = correlation(ds, di, dj);
    EXPECT_LT(std::abs(c), 5.0 / std::sqrt(static_cast<double>(count))) << "lag " << ds << di << dj;
  }
  // A different seed gives different numbers.
  EXPECT_NE(counter_normal(seed, 0, 0, 0), counter_normal(seed + 1, 0, 0, 0));
}

// ---- loss terms -----------------------------------------------------------------------------------

TEST(VaeMath, KlTermEqualsTheClosedFormAndTheQuadrature) {
  // KL(N(μ, σ²) ‖ N(0, 1)) = log(1/σ) + (σ² + μ²)/2 − ½, and ∫ q log(q/p) by the trapezoidal rule
  // on ±12σ around μ with 20001 points (spectrally accurate for a Gaussian integrand: < 1e-10).
  for (double mean : {-1.7, 0.0, 0.4, 2.5}) {
    for (double log_variance : {-3.0, -0.5, 0.0, 1.2}) {
      const double sigma = std::exp(0.5 * log_variance);
      const double closed = -std::log(sigma) + 0.5 * (sigma * sigma + mean * mean) - 0.5;
      EXPECT_NEAR(vae_math::kl_term(mean, log_variance), closed, 1e-14 * (1 + closed));
      const long points = 20001;
      const double a = mean - 12 * sigma, h = 24 * sigma / (points - 1);
      double integral = 0.0;
      for (long k = 0; k < points; ++k) {
        const double z = a + k * h, u = (z - mean) / sigma;
        const double log_q = -0.5 * u * u - std::log(sigma) - 0.5 * std::log(2 * M_PI);
        const double log_p = -0.5 * z * z - 0.5 * std::log(2 * M_PI);
        integral += (k == 0 || k == points - 1 ? 0.5 : 1.0) * h * std::exp(log_q) * (log_q - log_p);
      }
      EXPECT_NEAR(vae_math::kl_term(mean, log_variance), integral, 1e-9) << mean << " " << log_variance;
    }
  }
}

TEST(VaeMath, StableBernoulliEqualsTheNaiveFormWhereBothAreFinite) {
  // Naive: −x log σ(l) − (1 − x) log(1 − σ(l)). Its 1 − σ(l) loses digits as e^−|l|: the error
  // of the log is about ε·e^|l|, so the comparison allows 8ε(1 + e^|l|) up to |l| = 20.
  for (double logit = -20.0; logit <= 20.0; logit += 0.37) {
    for (double x : {0.0, 0.3, 0.5, 1.0}) {
      const double s = 1.0 / (1.0 + std::exp(-logit));
      const double naive = -x * std::log(s) - (1.0 - x) * std::log(1.0 - s);
      const double tolerance = 8 * 2.2e-16 * (1 + std::exp(std::abs(logit))) * (1 + std::abs(naive));
      EXPECT_NEAR(vae_math::bernoulli_nll(logit, x), naive, tolerance) << "l = " << logit << ", x = " << x;
      EXPECT_NEAR(vae_math::bernoulli_nll_slope(logit, x), s - x, 4e-16);
      // The fused form the engines use gives the same two numbers bit for bit.
      double slope = 0.0;
      EXPECT_EQ(vae_math::bernoulli_nll_with_slope(logit, x, slope), vae_math::bernoulli_nll(logit, x));
      EXPECT_EQ(slope, vae_math::bernoulli_nll_slope(logit, x));
    }
  }
  // Where the naive form overflows to ∞ or NaN, the stable one is the exact asymptote |l|·[wrong side].
  EXPECT_DOUBLE_EQ(vae_math::bernoulli_nll(800.0, 0.0), 800.0);
  EXPECT_DOUBLE_EQ(vae_math::bernoulli_nll(-800.0, 1.0), 800.0);
  EXPECT_DOUBLE_EQ(vae_math::bernoulli_nll(800.0, 1.0), 0.0);
  EXPECT_TRUE(std::isfinite(vae_math::bernoulli_nll(-100.0f, 0.7f)));
}

TEST(VaeMath, ActivationSlopesFromOutputsMatchTheDerivative) {
  // dy/da from the output against a central difference of the activation (h = 1e-5: error
  // h²·y'''/6 < 1e-10 for these smooth pieces, away from ELU's kink at 0).
  for (VaeActivation kind : {VaeActivation::Sigmoid, VaeActivation::Elu, VaeActivation::Softplus}) {
    for (double a : {-30.0, -4.0, -0.7, 0.3, 2.0, 9.0}) {
      const double h = 1e-5;
      const double fd = (vae_math::activate(kind, a + h) - vae_math::activate(kind, a - h)) / (2 * h);
      const double slope = vae_math::activation_slope(kind, vae_math::activate(kind, a));
      EXPECT_NEAR(slope, fd, 1e-9 * (1 + std::abs(fd))) << to_string(kind) << " a = " << a;
    }
  }
}

// ---- Adam -------------------------------------------------------------------------------------------

TEST(VaeAdam, TwoStepsMatchAHandComputation) {
  // p = 1, g₁ = 0.5, g₂ = −0.25 with α = 1e-3, β = (0.9, 0.999), ε = 1e-8 (Kingma & Ba 2015,
  // Algorithm 1), worked in 40-digit decimal arithmetic:
  //   t = 1: m = 0.05, v = 2.5e-4, m̂ = 0.5, v̂ = 0.25, p = 0.99900000002
  //   t = 2: m = 0.02, v = 3.1225e-4, m̂ = 0.10526…, v̂ = 0.15620…, p = 0.998733662987078
  // Tolerances: β₁ = 0.9 and β₂ = 0.999 are not binary fractions; their representation error
  // (≤ 1.1e-16) becomes a relative error of 1.1e-15 in 1 − β₁ and 1.1e-13 in 1 − β₂, hence in m
  // and v; the update of p (1e-3) inherits them, below 1e-15 absolute.
  double p = 1.0, m = 0.0, v = 0.0;
  const AdamOptions options;
  vae_math::adam_update(p, m, v, 0.5, adam_coefficients(options, 1));
  EXPECT_NEAR(m, 0.05, 2e-15 * 0.05);
  EXPECT_NEAR(v, 2.5e-4, 2e-13 * 2.5e-4);
  EXPECT_NEAR(p, 0.99900000002, 1e-15);
  vae_math::adam_update(p, m, v, -0.25, adam_coefficients(options, 2));
  EXPECT_NEAR(m, 0.02, 2e-15 * 0.05);  // 0.045 − 0.025: the error of the larger term
  EXPECT_NEAR(v, 3.1225e-4, 2e-13 * 3.1225e-4);
  EXPECT_NEAR(p, 0.9987336629870784616, 1e-15);
  EXPECT_THROW(adam_coefficients(options, 0), InputError);
}

// ---- the engine -----------------------------------------------------------------------------------

TEST(VaeLayout, LayersAreContiguousAndCountEveryParameter) {
  VaeArchitecture a = test::test_vae_architecture(VaeActivation::Sigmoid, VaeLikelihood::Bernoulli);
  const std::vector<VaeLayer> layers = vae_layers(a);
  ASSERT_EQ(layers.size(), 6u);
  const long expected[6][2] = {{7, 5}, {5, 5}, {5, 4}, {2, 5}, {5, 5}, {5, 7}};
  long offset = 0;
  for (int l = 0; l < 6; ++l) {
    EXPECT_EQ(layers[l].inputs, expected[l][0]);
    EXPECT_EQ(layers[l].outputs, expected[l][1]);
    EXPECT_EQ(layers[l].weight_offset, offset);
    EXPECT_EQ(layers[l].bias_offset, offset + expected[l][0] * expected[l][1]);
    offset = layers[l].bias_offset + expected[l][1];
  }
  EXPECT_EQ(a.parameter_count(), offset);
  // The paper's network at N = 1200: 2·(1200·512) + 2·512² + 512·4 + 2·512 + ... = 1,756,884.
  a.inputs = 1200;
  a.hidden = 512;
  EXPECT_EQ(a.parameter_count(), 1200 * 512 + 512 + 512 * 512 + 512 + 512 * 4 + 4 + 2 * 512 + 512 + 512 * 512 + 512 +
                                     512 * 1200 + 1200);
  // Glorot bounds hold and the biases start at zero.
  const std::vector<float> p = initial_vae_parameters(a, 3);
  for (const VaeLayer& layer : vae_layers(a)) {
    const double limit = std::sqrt(6.0 / (layer.inputs + layer.outputs));
    for (long k = layer.weight_offset; k < layer.bias_offset; ++k) ASSERT_LE(std::abs(p[k]), limit);
    for (long k = layer.bias_offset; k < layer.bias_offset + layer.outputs; ++k) ASSERT_EQ(p[k], 0.0f);
  }
  EXPECT_EQ(initial_vae_parameters(a, 3), p);
  EXPECT_NE(initial_vae_parameters(a, 4), p);
}

TEST(VaeCpu, GradientMatchesFiniteDifferencesForEveryParameter) {
  // Reference: the 4-point central difference (8[L(p+h) − L(p−h)] − [L(p+2h) − L(p−2h)])/(12h),
  // h = 1e-4, in double with the noise fixed by its key: truncation h⁴L⁽⁵⁾/30 ≈ 1e-17, rounding
  // about 18ε|L|/(12h) ≈ 1e-11. Required: |g − fd| < 1e-6 · max(|g|, |fd|, 1e-4), i.e. relative
  // 1e-6 and, for entries below 1e-4, absolute 1e-10 — both far above the reference's error.
  const std::uint64_t seed = 777;  // printed seed
  for (VaeActivation activation : {VaeActivation::Sigmoid, VaeActivation::Elu, VaeActivation::Softplus}) {
    for (VaeLikelihood likelihood : {VaeLikelihood::Bernoulli, VaeLikelihood::Gaussian}) {
      const VaeArchitecture a = test::test_vae_architecture(activation, likelihood);
      SCOPED_TRACE(to_string(activation) + ", " + to_string(likelihood));
      auto engine = make_vae_engine(cpu_device(), a, Precision::Float64, {});
      engine->load_data(test::random_vae_inputs(9, a.inputs, seed));
      const std::vector<long> batch = {4, 0, 7, 2};
      const NoiseKey noise{seed, 12};
      std::vector<double> p = test::perturbed_vae_parameters(a, seed), gradient, scratch;
      const BatchLoss loss = engine->loss_and_gradient(batch, noise, p, gradient);
      ASSERT_EQ(static_cast<long>(gradient.size()), a.parameter_count());
      EXPECT_GT(loss.kl, 0.0);
      EXPECT_GT(loss.reconstruction, 0.0);
      auto loss_at = [&](long k, double delta) {
        std::vector<double> q = p;
        q[static_cast<size_t>(k)] += delta;
        return engine->loss_and_gradient(batch, noise, q, scratch).total();
      };
      const double h = 1e-4;
      double worst = 0.0;
      for (long k = 0; k < a.parameter_count(); ++k) {
        const double fd = (8.0 * (loss_at(k, h) - loss_at(k, -h)) - (loss_at(k, 2 * h) - loss_at(k, -2 * h))) / (12 * h);
        const double g = gradient[static_cast<size_t>(k)];
        const double error = std::abs(g - fd) / std::max({std::abs(g), std::abs(fd), 1e-4});
        worst = std::max(worst, error);
        EXPECT_LT(error, 1e-6) << "parameter " << k << ": gradient " << g << ", finite difference " << fd;
      }
      char text[32];
      std::snprintf(text, sizeof text, "%.2e", worst);
      RecordProperty(to_string(activation) + "_" + to_string(likelihood) + "_worst_relative_error", text);
      std::printf("%s, %s: worst relative error %s over %ld parameters\n", to_string(activation).c_str(),
                  to_string(likelihood).c_str(), text, a.parameter_count());
    }
  }
}

TEST(ThetaDecoding, BinaryIsTheMeanThresholdedAtTheTwoLevelsOfTheMasks) {
  const VaeArchitecture a = test::test_vae_architecture(VaeActivation::Sigmoid, VaeLikelihood::Bernoulli);
  auto engine = make_vae_engine(cpu_device(), a, Precision::Float32, {});
  const std::vector<double> p = test::perturbed_vae_parameters(a, 5);
  engine->set_parameters(std::vector<float>(p.begin(), p.end()));
  VaeNormalisation normalisation;
  normalisation.theta_healthy = 0.1;
  normalisation.theta_infarct = 0.6;
  MatrixRM z(6, a.latent);
  for (long i = 0; i < z.size(); ++i) z.data()[i] = -2.0 + 0.37 * static_cast<double>(i);
  const MatrixRM mean = decode_theta(*engine, normalisation, z);
  // Thresholds at the quartiles of this untrained decoder's x̂, so that each splits the nodes.
  std::vector<double> x_sorted(static_cast<size_t>(mean.size()));
  for (long i = 0; i < mean.size(); ++i) x_sorted[static_cast<size_t>(i)] = (mean.data()[i] - 0.1) / 0.5;
  std::sort(x_sorted.begin(), x_sorted.end());
  for (const double quantile : {0.25, 0.5, 0.75}) {
    const double threshold = x_sorted[static_cast<size_t>(quantile * static_cast<double>(x_sorted.size()))] + 1e-4;
    ThetaDecoding binary;
    binary.binary = true;
    binary.threshold = threshold;
    const MatrixRM theta = decode_theta(*engine, normalisation, z, binary);
    ASSERT_EQ(theta.rows(), mean.rows());
    ASSERT_EQ(theta.cols(), mean.cols());
    long infarcted = 0;
    for (long i = 0; i < theta.size(); ++i) {
      // x̂ from the mean's θ, against the threshold (away from it by more than float rounding).
      const double x = (mean.data()[i] - 0.1) / 0.5;
      if (std::abs(x - threshold) < 1e-5) continue;
      EXPECT_EQ(theta.data()[i], x >= threshold ? 0.6 : 0.1) << "x̂ " << x << ", threshold " << threshold;
      infarcted += theta.data()[i] == 0.6 ? 1 : 0;
    }
    EXPECT_GT(infarcted, 0) << threshold;
    EXPECT_LT(infarcted, theta.size()) << threshold;
  }
  EXPECT_EQ(to_string(ThetaDecoding{}), "mean");
  EXPECT_EQ(to_string(ThetaDecoding{true, 0.5}), "binary@0.5");
  // The record reads back as the threshold used, to the last bit; anything else is refused.
  for (const double threshold : {0.4, 0.1 + 0.2, 0.123456789012345}) {
    const ThetaDecoding back = parse_theta_decoding(to_string(ThetaDecoding{true, threshold}));
    EXPECT_TRUE(back.binary);
    EXPECT_EQ(back.threshold, threshold);
  }
  EXPECT_FALSE(parse_theta_decoding("mean").binary);
  for (const char* bad : {"binary@0.5x", "binary@", "binary@1.5", "sharp", "binary@nan"}) {
    EXPECT_THROW(parse_theta_decoding(bad), InputError) << bad;
  }
}

TEST(VaeFactory, ACudaDeviceThatCannotServeIsAnErrorUnlessChosenByAuto) {
  const VaeArchitecture a = test::test_vae_architecture(VaeActivation::Sigmoid, VaeLikelihood::Bernoulli);
  Device cuda;
  cuda.kind = DeviceKind::Cuda;
  EXPECT_THROW(make_vae_engine(cuda, a), DeviceError);
  cuda.automatic = true;
  EXPECT_NE(make_vae_engine(cuda, a)->description().find("cpu"), std::string::npos);
}

TEST(VaeNames, AnUnknownActivationIsAConfigErrorAndLikelihoodsParse) {
  EXPECT_THROW(parse_vae_activation("relu", "vae.activation"), ConfigError);
  EXPECT_EQ(parse_vae_likelihood("gaussian", "vae.likelihood"), VaeLikelihood::Gaussian);
}

// ---- training loop ------------------------------------------------------------------------------

TEST(VaeTraining, SplitIsDeterministicDisjointAndComplete) {
  TrainOptions options;
  options.seed = 12;
  const DataSplit split = split_data(1000, options);
  EXPECT_EQ(split.validation.size(), 100u);
  EXPECT_EQ(split.train.size(), 900u);
  std::vector<int> seen(1000, 0);
  for (long i : split.train) ++seen[static_cast<size_t>(i)];
  for (long i : split.validation) ++seen[static_cast<size_t>(i)];
  for (int count : seen) ASSERT_EQ(count, 1);
  EXPECT_EQ(split_data(1000, options).validation, split.validation);
  options.seed = 13;
  EXPECT_NE(split_data(1000, options).validation, split.validation);
  options.validation_fraction = 1.0;
  EXPECT_THROW(split_data(1000, options), InputError);
}

// ---- reconstruction metrics ---------------------------------------------------------------------

TEST(VaeMetrics, OtsuAndDiceOnHandExamples) {
  // {0, 1, 2, 10}: between-class variances w₀w₁(m₀ − m₁)² of the three splits are
  // 0.1875·(13/3)² = 3.52, 0.25·5.5² = 7.56, 0.1875·9² = 15.19 → split between 2 and 10: 6.
  EXPECT_DOUBLE_EQ(otsu_threshold({10, 0, 2, 1}), 6.0);
  // Two clusters: the gap's midpoint.
  EXPECT_DOUBLE_EQ(otsu_threshold({0.8, 0.1, 0.85, 0.12, 0.9, 0.15}), 0.475);
  // Ties never split a value: {1, 1, 1, 5}.
  EXPECT_DOUBLE_EQ(otsu_threshold({1, 1, 5, 1}), 3.0);
  EXPECT_DOUBLE_EQ(otsu_threshold({2, 2}), 2.0);
  EXPECT_THROW(otsu_threshold({}), InputError);
  // |A| = 2, |B| = 2, |A ∩ B| = 1 → 0.5.
  EXPECT_DOUBLE_EQ(dice_coefficient({true, true, false, false}, {true, false, true, false}), 0.5);
  EXPECT_DOUBLE_EQ(dice_coefficient({false, false}, {false, false}), 1.0);
  EXPECT_THROW(dice_coefficient({true}, {true, false}), InputError);
}

}  // namespace
}  // namespace cardiobo
