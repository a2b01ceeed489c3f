// CPU/CUDA parity of the VAE engine (ctest label cuda; skipped without a device). Reference: the
// CPU engine (src/cpu/vae_cpu.cpp) in float32 on the same parameters, data and noise keys. What
// each engine must do on its own, bit-identical resumption included, is
// tests/backend/test_vae_backends.cpp.
//
// Tolerance for losses and gradients: both engines compute in float32 and differ only in the order
// of their sums (Eigen's and cuBLAS's GEMM blockings, the row reductions). A sum of k terms
// carries a relative error of about √k·ε to k·ε (ε = 6e-8); here k ≤ 300, so at worst 2e-5, and
// 1e-4 (for a loss, and for a gradient as a vector, whole and per layer) is above both engines'
// rounding but far below any error in a formula or an index (those move the result by O(1)).

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cardiobo/support/device.hpp"
#include "cardiobo/learning/vae.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

constexpr double kTolerance = 1e-4;

/// Large enough that the CUDA engine's GEMMs tile (300 inputs, 64 hidden, d = 3).
VaeArchitecture parity_architecture(VaeActivation activation, VaeLikelihood likelihood) {
  return test::test_vae_architecture(activation, likelihood, 300, 64, 3);
}

/// Glorot weights with random biases N(0, 0.1²), so that no bias gradient hides behind zeros.
std::vector<double> random_parameters(const VaeArchitecture& a, std::uint64_t seed) {
  const std::vector<float> initial = initial_vae_parameters(a, seed);
  std::vector<double> p(initial.begin(), initial.end());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 0.1);
  for (const VaeLayer& layer : vae_layers(a)) {
    for (long k = layer.bias_offset; k < layer.bias_offset + layer.outputs; ++k) p[static_cast<size_t>(k)] = normal(rng);
  }
  // Round to float, the precision both engines compute in.
  for (double& v : p) v = static_cast<float>(v);
  return p;
}

std::vector<long> random_rows(long count, long samples, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<long> pick(0, samples - 1);
  std::vector<long> rows(static_cast<size_t>(count));
  for (long& r : rows) r = pick(rng);
  return rows;
}

/// ‖a − b‖ / ‖b‖ over [first, last).
template <class A, class B>
double relative_error(const A& a, const B& b, long first, long last) {
  double difference = 0.0, reference = 0.0;
  for (long k = first; k < last; ++k) {
    const double d = static_cast<double>(a[static_cast<size_t>(k)]) - static_cast<double>(b[static_cast<size_t>(k)]);
    difference += d * d;
    reference += static_cast<double>(b[static_cast<size_t>(k)]) * static_cast<double>(b[static_cast<size_t>(k)]);
  }
  return std::sqrt(difference / reference);
}

double relative_error(const FloatMatrixRM& a, const FloatMatrixRM& b) {
  return (a.cast<double>() - b.cast<double>()).norm() / b.cast<double>().norm();
}

std::unique_ptr<VaeEngine> gpu_engine(const VaeArchitecture& a) {
  return make_vae_engine(resolve_device("cuda"), a, Precision::Float32, {});
}

struct ParityCase {
  VaeActivation activation;
  VaeLikelihood likelihood;
  long batch;
};

class VaeCudaParity : public ::testing::TestWithParam<ParityCase> {};

TEST_P(VaeCudaParity, LossAndGradientMatchTheCpuEngine) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const ParityCase c = GetParam();
  const VaeArchitecture a = parity_architecture(c.activation, c.likelihood);
  const std::uint64_t seed = 4100 + static_cast<std::uint64_t>(c.batch);  // printed seed
  SCOPED_TRACE(to_string(c.activation) + ", " + to_string(c.likelihood) + ", batch " + std::to_string(c.batch) +
               ", seed " + std::to_string(seed));
  const FloatMatrixRM x = test::random_vae_inputs(200, a.inputs, seed);
  auto cpu = make_vae_engine(cpu_device(), a, Precision::Float32, {});
  auto gpu = gpu_engine(a);
  EXPECT_NE(gpu->description().find("cuda"), std::string::npos);
  cpu->load_data(x);
  gpu->load_data(x);
  const std::vector<long> batch = random_rows(c.batch, 200, seed);
  const NoiseKey noise{seed, 17};
  const std::vector<double> p = random_parameters(a, seed);
  std::vector<double> cpu_gradient, gpu_gradient;
  const BatchLoss cpu_loss = cpu->loss_and_gradient(batch, noise, p, cpu_gradient);
  const BatchLoss gpu_loss = gpu->loss_and_gradient(batch, noise, p, gpu_gradient);
  EXPECT_EQ(gpu_loss.samples, c.batch);
  EXPECT_LT(std::abs(gpu_loss.reconstruction - cpu_loss.reconstruction), kTolerance * cpu_loss.reconstruction);
  EXPECT_LT(std::abs(gpu_loss.kl - cpu_loss.kl), kTolerance * cpu_loss.kl);
  ASSERT_EQ(gpu_gradient.size(), cpu_gradient.size());
  const double whole = relative_error(gpu_gradient, cpu_gradient, 0, a.parameter_count());
  std::printf("%s, %s, batch %ld: gradient relative error %.2e\n", to_string(c.activation).c_str(),
              to_string(c.likelihood).c_str(), c.batch, whole);
  EXPECT_LT(whole, kTolerance);
  const std::vector<VaeLayer> layers = vae_layers(a);
  for (size_t l = 0; l < layers.size(); ++l) {
    const long last = layers[l].bias_offset + layers[l].outputs;
    EXPECT_LT(relative_error(gpu_gradient, cpu_gradient, layers[l].weight_offset, last), kTolerance) << "layer " << l;
  }
  // The engine's own parameters were not touched.
  EXPECT_EQ(gpu->parameters(), initial_vae_parameters(a, 0));
}

std::vector<ParityCase> all_cases() {
  std::vector<ParityCase> cases;
  for (VaeActivation activation : {VaeActivation::Sigmoid, VaeActivation::Elu, VaeActivation::Softplus})
    for (VaeLikelihood likelihood : {VaeLikelihood::Bernoulli, VaeLikelihood::Gaussian})
      for (long batch : {1L, 37L, 128L}) cases.push_back({activation, likelihood, batch});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(EveryActivationLikelihoodAndBatch, VaeCudaParity, ::testing::ValuesIn(all_cases()),
                         [](const ::testing::TestParamInfo<ParityCase>& info) {
                           return to_string(info.param.activation) + "_" + to_string(info.param.likelihood) + "_" +
                                  std::to_string(info.param.batch);
                         });

/// Sets both engines to the same random point with fresh Adam state.
void same_start(VaeEngine& cpu, VaeEngine& gpu, const VaeArchitecture& a, std::uint64_t seed) {
  const std::vector<double> p = random_parameters(a, seed);
  const std::vector<float> start(p.begin(), p.end());
  cpu.set_parameters(start);
  gpu.set_parameters(start);
  cpu.set_optimizer_state({});
  gpu.set_optimizer_state({});
}

/// Parameters after a few Adam steps, as the distance from the CPU's relative to the CPU's
/// distance travelled. Adam divides each gradient entry by its own running magnitude, so an entry
/// whose gradient is near zero moves by up to the learning rate on either engine, whatever its
/// rounding; 1e-2 of the whole update bounds those few entries and still fails on a wrong step.
double update_error(const std::vector<float>& gpu, const std::vector<float>& cpu, const std::vector<float>& start) {
  double difference = 0.0, travelled = 0.0;
  for (size_t k = 0; k < cpu.size(); ++k) {
    difference += std::pow(double(gpu[k]) - cpu[k], 2);
    travelled += std::pow(double(cpu[k]) - start[k], 2);
  }
  return std::sqrt(difference / travelled);
}

TEST(VaeCuda, TrainStepsAndEpochsMatchTheCpuEngine) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const VaeArchitecture a = parity_architecture(VaeActivation::Sigmoid, VaeLikelihood::Bernoulli);
  const std::uint64_t seed = 5150;  // printed seed
  const MaskMatrix masks = test::random_vae_masks(500, a.inputs, seed);
  auto cpu = make_vae_engine(cpu_device(), a, Precision::Float32, {});
  auto gpu = gpu_engine(a);
  cpu->load_data(masks);
  gpu->load_data(masks);

  // train_step, three steps of batch 64.
  same_start(*cpu, *gpu, a, seed);
  const std::vector<float> start = cpu->parameters();
  for (std::uint64_t step = 1; step <= 3; ++step) {
    const std::vector<long> batch = random_rows(64, 500, seed + step);
    const BatchLoss c = cpu->train_step(batch, NoiseKey{seed, step});
    const BatchLoss g = gpu->train_step(batch, NoiseKey{seed, step});
    EXPECT_LT(std::abs(g.total() - c.total()), kTolerance * c.total()) << "step " << step;
  }
  EXPECT_EQ(gpu->optimizer_step(), 3);
  EXPECT_LT(update_error(gpu->parameters(), cpu->parameters(), start), 1e-2);
  const AdamState cpu_adam = cpu->optimizer_state(), gpu_adam = gpu->optimizer_state();
  EXPECT_LT(relative_error(gpu_adam.first_moment, cpu_adam.first_moment, 0, a.parameter_count()), kTolerance);
  EXPECT_LT(relative_error(gpu_adam.second_moment, cpu_adam.second_moment, 0, a.parameter_count()), kTolerance);

  // train_epoch: 7 batches of 64 (graph replays) and a short one of 2 (direct launches).
  same_start(*cpu, *gpu, a, seed + 1);
  const std::vector<float> epoch_start = cpu->parameters();
  const std::vector<long> order = random_rows(7 * 64 + 2, 500, seed + 9);
  const NoiseKey first{seed, 1};
  const BatchLoss c = cpu->train_epoch(order, 64, first);
  const BatchLoss g = gpu->train_epoch(order, 64, first);
  EXPECT_EQ(g.samples, c.samples);
  EXPECT_LT(std::abs(g.reconstruction - c.reconstruction), kTolerance * c.reconstruction);
  EXPECT_LT(std::abs(g.kl - c.kl), kTolerance * c.kl);
  EXPECT_EQ(gpu->optimizer_step(), 8);
  EXPECT_LT(update_error(gpu->parameters(), cpu->parameters(), epoch_start), 1e-2);

  // The graph replays take exactly the steps train_step takes (same kernels, same cursor maths):
  // a second GPU engine stepping batch by batch ends bit for bit where train_epoch did.
  auto stepwise = gpu_engine(a);
  stepwise->load_data(masks);
  stepwise->set_parameters(epoch_start);
  for (long k = 0; k < 8; ++k) {
    const std::vector<long> batch(order.begin() + 64 * k, order.begin() + std::min<long>(64 * (k + 1), static_cast<long>(order.size())));
    stepwise->train_step(batch, NoiseKey{seed, 1 + static_cast<std::uint64_t>(k)});
  }
  EXPECT_EQ(stepwise->parameters(), gpu->parameters());
  EXPECT_EQ(stepwise->optimizer_state().second_moment, gpu->optimizer_state().second_moment);
}

TEST(VaeCuda, EvaluateEncodeAndDecodeMatchTheCpuEngine) {
  if (cuda_device_count() == 0) GTEST_SKIP() << "no CUDA device visible";
  const VaeArchitecture a = parity_architecture(VaeActivation::Elu, VaeLikelihood::Bernoulli);
  const std::uint64_t seed = 6060;  // printed seed
  const FloatMatrixRM x = test::random_vae_inputs(1500, a.inputs, seed);  // two chunks of evaluate/encode
  auto cpu = make_vae_engine(cpu_device(), a, Precision::Float32, {});
  auto gpu = gpu_engine(a);
  const std::vector<double> p = random_parameters(a, seed);
  cpu->set_parameters(std::vector<float>(p.begin(), p.end()));
  gpu->set_parameters(std::vector<float>(p.begin(), p.end()));
  cpu->load_data(x);
  gpu->load_data(x);
  std::vector<long> all(1500);
  for (long i = 0; i < 1500; ++i) all[static_cast<size_t>(i)] = 1499 - i;
  const BatchLoss c = cpu->evaluate(all, NoiseKey{seed, 3});
  const BatchLoss g = gpu->evaluate(all, NoiseKey{seed, 3});
  EXPECT_EQ(g.samples, 1500);
  EXPECT_LT(std::abs(g.reconstruction - c.reconstruction), kTolerance * c.reconstruction);
  EXPECT_LT(std::abs(g.kl - c.kl), kTolerance * c.kl);

  const VaeEncoding ce = cpu->encode(x), ge = gpu->encode(x);
  EXPECT_LT(relative_error(ge.mean, ce.mean), kTolerance);
  EXPECT_LT(relative_error(ge.log_variance, ce.log_variance), kTolerance);
  // The loaded rows in their own order go through the same chunks as encode(x): equal bit for bit.
  std::vector<long> in_order(1500);
  for (long i = 0; i < 1500; ++i) in_order[static_cast<size_t>(i)] = i;
  const VaeEncoding loaded = gpu->encode_loaded(in_order);
  EXPECT_EQ(loaded.mean, ge.mean);
  EXPECT_EQ(loaded.log_variance, ge.log_variance);

  const FloatMatrixRM cd = cpu->decode(ce.mean), gd = gpu->decode(ce.mean);
  EXPECT_LT(relative_error(gd, cd), kTolerance);
  EXPECT_GT(gd.minCoeff(), 0.0f);
  EXPECT_LT(gd.maxCoeff(), 1.0f);
}

}  // namespace
}  // namespace cardiobo
