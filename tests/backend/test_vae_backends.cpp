// The VAE engine's contract, written once and run on every backend present through the public
// factory (cpu in float32 and float64; cuda in float32, skipped without a device): the noise is
// keyed by sample, a training step is one Adam step on the gradient, evaluate and encode agree,
// bad input is refused, and a float32 run resumed from a checkpoint is the uninterrupted one to the
// bit.
// The maths against closed forms and finite differences is tests/unit/test_vae.cpp; the CUDA
// engine against the CPU one is tests/cuda/test_vae_parity.cpp.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/learning/vae.hpp"
#include "backend_target.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::perturbed_vae_parameters;
using test::random_vae_inputs;
using test::test_vae_architecture;

using test::BackendTarget;
using test::target_name;

class VaeBackend : public test::BackendTest {
 protected:
  std::unique_ptr<VaeEngine> engine(const VaeArchitecture& architecture) const {
    return make_vae_engine(device, architecture, GetParam().precision, {});
  }
  bool float64() const { return GetParam().precision == Precision::Float64; }
};

TEST_P(VaeBackend, NoiseIsKeyedBySampleNotByBatchPosition) {
  // The loss of a batch is the mean of its samples' losses, each with its own ε(sample index):
  // the same in any batch composition and order. float64: agreement to rounding, 1e-12. float32:
  // a batch of 3 and a batch of 1 may take different GEMM kernels, whose sums of at most 7 terms
  // round differently (7ε ≈ 4e-7 relative per layer, six layers), well inside 1e-5.
  const VaeArchitecture a = test_vae_architecture(VaeActivation::Elu, VaeLikelihood::Bernoulli);
  auto vae = engine(a);
  vae->load_data(random_vae_inputs(6, a.inputs, 31));
  const NoiseKey noise{5, 9};
  const std::vector<double> p = perturbed_vae_parameters(a, 31);
  std::vector<double> g;
  const double together = vae->loss_and_gradient({5, 1, 3}, noise, p, g).total();
  double apart = 0.0;
  for (long i : {3L, 5L, 1L}) apart += vae->loss_and_gradient({i}, noise, p, g).total() / 3.0;
  EXPECT_NEAR(together, apart, (float64() ? 1e-12 : 1e-5) * together);
  // Another stream draws other noise: the loss changes.
  EXPECT_NE(vae->loss_and_gradient({5, 1, 3}, NoiseKey{5, 10}, p, g).total(), together);
}

TEST_P(VaeBackend, TrainStepIsOneAdamStepOnTheGradient) {
  // Reference: loss_and_gradient at the engine's parameters, then vae_math::adam_update per entry
  // on the host in the engine's precision. The engine takes the same gradient and runs the same
  // adam_update (one rounding per multiply-add on the host as on a GPU), so the float32 export of
  // parameters and moments agrees exactly.
  const VaeArchitecture a = test_vae_architecture(VaeActivation::Softplus, VaeLikelihood::Gaussian);
  auto vae = engine(a);
  vae->load_data(random_vae_inputs(8, a.inputs, 44));
  const std::vector<double> start = perturbed_vae_parameters(a, 44);
  vae->set_parameters(std::vector<float>(start.begin(), start.end()));
  const std::vector<float> start_f = vae->parameters();
  const std::vector<long> batch = {1, 6, 3};
  const auto expect_two_adam_steps = [&](auto precision) {
    using S = decltype(precision);
    std::vector<S> p(start_f.begin(), start_f.end()), m(p.size(), S(0)), v(p.size(), S(0));
    std::vector<double> g;
    for (long step = 1; step <= 2; ++step) {
      const NoiseKey noise{44, static_cast<std::uint64_t>(step)};
      const BatchLoss expected = vae->loss_and_gradient(batch, noise, std::vector<double>(p.begin(), p.end()), g);
      const BatchLoss loss = vae->train_step(batch, noise);
      EXPECT_EQ(loss.total(), expected.total());
      const vae_math::AdamCoefficients c = adam_coefficients(AdamOptions{}, step);
      for (size_t k = 0; k < p.size(); ++k) vae_math::adam_update(p[k], m[k], v[k], static_cast<S>(g[k]), c);
    }
    EXPECT_EQ(vae->optimizer_step(), 2);
    EXPECT_EQ(vae->parameters(), std::vector<float>(p.begin(), p.end()));
    const AdamState state = vae->optimizer_state();
    EXPECT_EQ(state.first_moment, std::vector<float>(m.begin(), m.end()));
    EXPECT_EQ(state.second_moment, std::vector<float>(v.begin(), v.end()));
  };
  if (float64()) {
    expect_two_adam_steps(0.0);
  } else {
    expect_two_adam_steps(0.0f);
  }
}

TEST_P(VaeBackend, EvaluateReportsTheClosedFormKlOfTheEncoding) {
  // The KL part of evaluate is the mean of ½Σ(μ² + σ² − 1 − log σ²) over encode's outputs
  // (float32: sums of ~100 terms of size ~1, so 1e-5 relative).
  VaeArchitecture a = test_vae_architecture(VaeActivation::Sigmoid, VaeLikelihood::Bernoulli);
  a.latent = 3;
  auto vae = engine(a);
  const std::vector<double> p = perturbed_vae_parameters(a, 8);
  vae->set_parameters(std::vector<float>(p.begin(), p.end()));
  const FloatMatrixRM x = random_vae_inputs(40, a.inputs, 8);
  vae->load_data(x);
  std::vector<long> all(40);
  for (long i = 0; i < 40; ++i) all[static_cast<size_t>(i)] = i;
  const BatchLoss loss = vae->evaluate(all, NoiseKey{1, 2});
  const VaeEncoding encoding = vae->encode(x);
  const VaeEncoding loaded = vae->encode_loaded(all);
  EXPECT_EQ(encoding.mean, loaded.mean);
  EXPECT_EQ(encoding.log_variance, loaded.log_variance);
  double kl = 0.0;
  for (long i = 0; i < 40; ++i)
    for (long j = 0; j < a.latent; ++j) {
      const double mu = encoding.mean(i, j), lv = encoding.log_variance(i, j);
      kl += 0.5 * (mu * mu + std::exp(lv) - 1 - lv) / 40.0;
    }
  EXPECT_NEAR(loss.kl, kl, 1e-5 * kl);
  EXPECT_EQ(loss.samples, 40);
  // The decoder mean of a Bernoulli model is a probability.
  const FloatMatrixRM mean = vae->decode(encoding.mean);
  ASSERT_EQ(mean.rows(), 40);
  ASSERT_EQ(mean.cols(), a.inputs);
  EXPECT_GT(mean.minCoeff(), 0.0f);
  EXPECT_LT(mean.maxCoeff(), 1.0f);
}

TEST_P(VaeBackend, BadInputIsRefusedWithItsLocation) {
  const VaeArchitecture a = test_vae_architecture(VaeActivation::Sigmoid, VaeLikelihood::Bernoulli);
  auto vae = engine(a);
  MaskMatrix masks = MaskMatrix::Zero(3, a.inputs);
  masks(2, 4) = 2;
  try {
    vae->load_data(masks);
    FAIL() << "a mask value of 2 was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sample 2 at node 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(vae->load_data(MaskMatrix(MaskMatrix::Zero(3, a.inputs + 1))), InputError);
  FloatMatrixRM x = random_vae_inputs(3, a.inputs, 1);
  x(1, 1) = 1.5f;
  EXPECT_THROW(vae->load_data(x), InputError);
  vae->load_data(MaskMatrix(MaskMatrix::Ones(3, a.inputs)));
  EXPECT_THROW(vae->train_step({0, 3}, NoiseKey{}), InputError);
  EXPECT_THROW(vae->set_parameters(std::vector<float>(5, 0.0f)), InputError);
}

// A checkpoint holds the parameters and Adam's moments in float32 (VaeState), so only an engine
// that computes in float32 resumes bit for bit: a float64 one would go on from rounded values.
class VaeFloat32Backend : public VaeBackend {};

TEST_P(VaeFloat32Backend, ResumingFromACheckpointReproducesAnUninterruptedRun) {
  // 4 epochs straight against 2 epochs, the state copied into a fresh engine, 2 more: the
  // parameters, Adam moments and curve must be bit-identical (same backend, same thread count).
  VaeArchitecture a;
  a.inputs = 20;
  a.hidden = 16;
  a.latent = 2;
  const MaskMatrix masks = test::random_vae_masks(300, a.inputs, 2718);  // printed seed
  TrainOptions options;
  options.epochs = 4;
  options.batch = 32;
  options.seed = 99;

  auto straight = engine(a);
  straight->load_data(masks);
  VaeState uninterrupted = initial_vae_state(a, options);
  long callbacks = 0;
  train_vae(*straight, uninterrupted, [&](const VaeState& s) { EXPECT_EQ(s.epoch, ++callbacks); });
  EXPECT_EQ(callbacks, 4);
  ASSERT_EQ(uninterrupted.curve.size(), 4u);

  VaeState checkpoint;
  {
    auto first = engine(a);
    first->load_data(masks);
    VaeState state = initial_vae_state(a, options);
    state.options.epochs = 2;
    train_vae(*first, state);
    checkpoint = state;  // what a file would hold
  }
  checkpoint.options.epochs = 4;
  auto second = engine(a);
  second->load_data(masks);
  train_vae(*second, checkpoint);

  EXPECT_EQ(checkpoint.epoch, 4);
  EXPECT_EQ(checkpoint.parameters, uninterrupted.parameters);
  EXPECT_EQ(checkpoint.adam.step, uninterrupted.adam.step);
  EXPECT_EQ(checkpoint.adam.first_moment, uninterrupted.adam.first_moment);
  EXPECT_EQ(checkpoint.adam.second_moment, uninterrupted.adam.second_moment);
  ASSERT_EQ(checkpoint.curve.size(), 4u);
  for (size_t e = 0; e < 4; ++e) {
    EXPECT_EQ(checkpoint.curve[e].train.total(), uninterrupted.curve[e].train.total());
    EXPECT_EQ(checkpoint.curve[e].validation.total(), uninterrupted.curve[e].validation.total());
  }
  EXPECT_EQ(uninterrupted.adam.step, 4 * ((270 + 31) / 32));
  // A checkpoint refuses data of another size.
  auto other = engine(a);
  other->load_data(MaskMatrix(masks.topRows(200)));
  checkpoint.options.epochs = 5;
  EXPECT_THROW(train_vae(*other, checkpoint), InputError);
}

INSTANTIATE_TEST_SUITE_P(Backends, VaeBackend,
                         ::testing::Values(BackendTarget{DeviceKind::Cpu, Precision::Float32},
                                           BackendTarget{DeviceKind::Cpu, Precision::Float64},
                                           BackendTarget{DeviceKind::Cuda, Precision::Float32}),
                         target_name);
INSTANTIATE_TEST_SUITE_P(Backends, VaeFloat32Backend,
                         ::testing::Values(BackendTarget{DeviceKind::Cpu, Precision::Float32},
                                           BackendTarget{DeviceKind::Cuda, Precision::Float32}),
                         target_name);

}  // namespace
}  // namespace cardiobo
