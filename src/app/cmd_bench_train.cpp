// cardiobo bench train: VAE training throughput (docs/vae.md) at the paper's scale — N ≈ 1.2 k
// nodes, ~120 k masks, batch 128, 85 epochs, d = 2 — measured over a few epochs after a warm-up,
// with the projected time of a whole training run. tools/reference/vae_torch.py times the same
// network in PyTorch from the --export folder.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

#include "app/app.hpp"
#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/learning/vae.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo::app {

namespace {

struct BenchTrainOptions {
  std::string device = "auto";
  long nodes = 1200, samples = 120000, epochs = 85, batch = 128, latent = 2, hidden = 512;
  long measure_epochs = 2;
  std::string activation = "sigmoid", likelihood = "bernoulli";
  std::string export_folder;
  std::uint64_t seed = 1;
};

/// Masks of the right shape: each sample one run of consecutive nodes covering 2–40% of the
/// heart (the dataset's size range, docs/dataset.md). The values do not change the arithmetic of
/// a training step, so region growing on a generated heart is not worth its time here.
MaskMatrix synthetic_masks(long samples, long nodes, std::uint64_t seed) {
  MaskMatrix masks = MaskMatrix::Zero(samples, nodes);
  const long smallest = std::max(1L, nodes / 50), largest = std::max(smallest, 2 * nodes / 5);
  for (long i = 0; i < samples; ++i) {
    const auto row = static_cast<std::uint32_t>(i);
    const long size = smallest + static_cast<long>(counter_bits64(seed, 0, row, 0) % static_cast<std::uint64_t>(largest - smallest + 1));
    const long start = static_cast<long>(counter_bits64(seed, 1, row, 0) % static_cast<std::uint64_t>(nodes - size + 1));
    masks.row(i).segment(start, size).setOnes();
  }
  return masks;
}

/// Multiply-adds of one sample's training step: the forward pass Σ in·out over the six layers,
/// and the backward pass twice that (weight and input gradients) less the first layer's input
/// gradient, which is never formed.
double multiply_adds_per_sample(const VaeArchitecture& a) {
  double forward = 0.0;
  for (const VaeLayer& layer : vae_layers(a)) forward += static_cast<double>(layer.inputs) * layer.outputs;
  return 3.0 * forward - static_cast<double>(a.inputs) * a.hidden;
}

int run_bench_train(const BenchTrainOptions& options, const Device& device) {
  if (options.measure_epochs < 1) throw InputError("bench train: --measure-epochs must be ≥ 1");
  if (options.samples < 2) throw InputError("bench train: --samples must be ≥ 2");
  VaeArchitecture architecture;
  architecture.inputs = options.nodes;
  architecture.hidden = options.hidden;
  architecture.latent = options.latent;
  architecture.activation = parse_vae_activation(options.activation, "--activation");
  architecture.likelihood = parse_vae_likelihood(options.likelihood, "--likelihood");
  architecture.validate();
  TrainOptions train;
  train.epochs = options.epochs;
  train.batch = options.batch;
  train.seed = options.seed;
  if (train.batch < 1) throw InputError("bench train: --batch must be ≥ 1");
  const DataSplit split = split_data(options.samples, train);

  const auto engine = make_vae_engine(device, architecture, Precision::Float32, AdamOptions{});
  std::printf("cardiobo bench train on %s: N = %ld, H = %ld, d = %ld, %s + %s, %ld samples (%zu train, %zu validation), "
              "batch %ld, float32\n",
              engine->description().c_str(), architecture.inputs, architecture.hidden, architecture.latent,
              options.activation.c_str(), options.likelihood.c_str(), options.samples, split.train.size(),
              split.validation.size(), train.batch);
  std::fflush(stdout);
  engine->load_data(synthetic_masks(options.samples, options.nodes, options.seed));
  const VaeState fresh = initial_vae_state(architecture, train);
  const NoiseKey validation_noise{options.seed, 0};

  // Warm-up: a few full batches and a short one (graph capture, cuBLAS heuristics, thread start-up)
  // and one validation chunk; then back to the initial state.
  {
    const long rows = std::min<long>(static_cast<long>(split.train.size()), 4 * train.batch + train.batch / 2);
    engine->set_parameters(fresh.parameters);
    engine->train_epoch(std::vector<long>(split.train.begin(), split.train.begin() + rows), train.batch, NoiseKey{options.seed, 1});
    if (!split.validation.empty()) {
      engine->evaluate(std::vector<long>(split.validation.begin(), split.validation.begin() +
                                                                       std::min<long>(1024, static_cast<long>(split.validation.size()))),
                       validation_noise);
    }
  }
  engine->set_parameters(fresh.parameters);
  engine->set_optimizer_state({});

  const double train_count = static_cast<double>(split.train.size());
  std::printf("%6s %12s %14s %12s %14s %10s\n", "epoch", "train s", "validation s", "samples/s", "GFLOP/s", "loss");
  double train_seconds = 0.0, validation_seconds = 0.0;
  std::mt19937_64 rng(options.seed);
  std::vector<long> order = split.train;
  for (long epoch = 1; epoch <= options.measure_epochs; ++epoch) {
    std::shuffle(order.begin(), order.end(), rng);
    auto start = std::chrono::steady_clock::now();
    const BatchLoss loss = engine->train_epoch(
        order, train.batch, NoiseKey{options.seed, static_cast<std::uint64_t>(engine->optimizer_step() + 1)});
    const double t_train = seconds_since(start);
    start = std::chrono::steady_clock::now();
    if (!split.validation.empty()) engine->evaluate(split.validation, validation_noise);
    const double t_validation = seconds_since(start);
    train_seconds += t_train;
    validation_seconds += t_validation;
    std::printf("%6ld %12.3f %14.3f %12.4g %14.4g %10.4g\n", epoch, t_train, t_validation, train_count / t_train,
                2.0 * multiply_adds_per_sample(architecture) * train_count / t_train * 1e-9, loss.total());
    std::fflush(stdout);
  }
  const double per_epoch_train = train_seconds / options.measure_epochs;
  const double per_epoch_validation = validation_seconds / options.measure_epochs;
  const double per_epoch = per_epoch_train + per_epoch_validation;
  const double samples_per_s = train_count / per_epoch_train;
  const double projected = per_epoch * static_cast<double>(options.epochs);
  std::printf("mean of %ld epochs: %.3f s per epoch (%.3f s training + %.3f s validation), %.4g training samples/s, "
              "%.4g GFLOP/s\n",
              options.measure_epochs, per_epoch, per_epoch_train, per_epoch_validation, samples_per_s,
              2.0 * multiply_adds_per_sample(architecture) * samples_per_s * 1e-9);
  std::printf("projected: %ld epochs in %.1f s (%.2f min)\n", options.epochs, projected, projected / 60.0);
  if (!options.export_folder.empty()) {
    std::filesystem::create_directories(options.export_folder);
    const std::string path = options.export_folder + "/cardiobo_train.tsv";
    std::FILE* results = std::fopen(path.c_str(), "w");
    if (!results) throw FileError(path + ": cannot be written");
    std::fprintf(results,
                 "device\tnodes\thidden\tlatent\tactivation\tlikelihood\tsamples\ttrain_samples\tvalidation_samples\t"
                 "batch\tepochs\tmeasure_epochs\ttrain_seconds_per_epoch\tvalidation_seconds_per_epoch\t"
                 "seconds_per_epoch\tsamples_per_s\tprojected_total_s\n");
    std::fprintf(results, "%s\t%ld\t%ld\t%ld\t%s\t%s\t%ld\t%zu\t%zu\t%ld\t%ld\t%ld\t%.6f\t%.6f\t%.6f\t%.6g\t%.4f\n",
                 engine->description().c_str(), architecture.inputs, architecture.hidden, architecture.latent,
                 options.activation.c_str(), options.likelihood.c_str(), options.samples, split.train.size(),
                 split.validation.size(), train.batch, options.epochs, options.measure_epochs, per_epoch_train,
                 per_epoch_validation, per_epoch, samples_per_s, projected);
    std::fclose(results);
    spdlog::info("bench train: figures written to {}", path);
  }
  return 0;
}

}  // namespace

Runner add_bench_train(CLI::App& bench, Runner others) {
  auto options = std::make_shared<BenchTrainOptions>();
  CLI::App* train = bench.add_subcommand(
      "train", "VAE training: samples per second and the projected time of a whole run (paper scale by default)");
  add_device_option(*train, options->device);
  train->add_option("--nodes", options->nodes, "N, the heart's node count")->capture_default_str();
  train->add_option("--samples", options->samples, "Masks in the data set (10% held out for validation)")->capture_default_str();
  train->add_option("--epochs", options->epochs, "Epochs of the projected run")->capture_default_str();
  train->add_option("--batch", options->batch, "Batch size")->capture_default_str();
  train->add_option("--latent-dim", options->latent, "d, the latent dimension")->capture_default_str();
  train->add_option("--hidden", options->hidden, "Width of the hidden layers")->capture_default_str();
  train->add_option("--activation", options->activation, "sigmoid, elu or softplus")->capture_default_str();
  train->add_option("--likelihood", options->likelihood, "bernoulli or gaussian")->capture_default_str();
  train->add_option("--measure-epochs", options->measure_epochs, "Epochs timed after the warm-up")->capture_default_str();
  train->add_option("--seed", options->seed, "Seed of the masks, the initialisation and the epoch order")->capture_default_str()->check(seed_range());
  train->add_option("--export", options->export_folder,
                    "Write cardiobo's figures (cardiobo_train.tsv) here, for tools/reference/vae_torch.py");
  return when_parsed(train, [options](const Device& device) { return run_bench_train(*options, device); },
                     std::move(others));
}

}  // namespace cardiobo::app
