// The backend-neutral part of the VAE (docs/vae.md): architecture and parameter layout,
// initialisation, device dispatch, the training loop with its deterministic split and epoch
// order, and the reconstruction metrics.

#include "cardiobo/learning/vae.hpp"

#include <fmt/format.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo {

namespace {

/// Purposes of derive_seed, one per use of the user's seed, so that no two draw the same numbers.
enum SeedPurpose : std::uint64_t { kInitialisation = 1, kSplit = 2, kShuffle = 3, kTrainingNoise = 4,
                                   kValidationNoise = 5 };

/// Fisher–Yates with counter-based draws: the permutation depends on (seed, stream) only, not on
/// the standard library's distributions (whose algorithms differ between implementations).
/// r mod (i + 1) is biased by at most (i + 1)/2⁶⁴, immaterial for any data set.
void shuffle(std::vector<long>& values, std::uint64_t seed, std::uint64_t stream) {
  for (long i = static_cast<long>(values.size()) - 1; i > 0; --i) {
    const std::uint64_t r = counter_bits64(seed, stream, static_cast<std::uint32_t>(i),
                                           static_cast<std::uint32_t>(static_cast<std::uint64_t>(i) >> 32));
    const long j = static_cast<long>(r % static_cast<std::uint64_t>(i + 1));
    std::swap(values[static_cast<size_t>(i)], values[static_cast<size_t>(j)]);
  }
}

void accumulate(BatchLoss& sum, const BatchLoss& part) {
  sum.reconstruction += part.reconstruction * part.samples;
  sum.kl += part.kl * part.samples;
  sum.samples += part.samples;
}

void finish_mean(BatchLoss& sum) {
  if (sum.samples == 0) return;
  sum.reconstruction /= sum.samples;
  sum.kl /= sum.samples;
}

bool same_architecture(const VaeArchitecture& a, const VaeArchitecture& b) {
  return a.inputs == b.inputs && a.hidden == b.hidden && a.latent == b.latent && a.activation == b.activation &&
         a.likelihood == b.likelihood;
}

}  // namespace

long VaeArchitecture::parameter_count() const {
  long count = 0;
  for (const VaeLayer& layer : vae_layers(*this)) count += layer.inputs * layer.outputs + layer.outputs;
  return count;
}

void require_parameter_length(const VaeArchitecture& architecture, std::size_t length, const char* what) {
  const long expected = architecture.parameter_count();
  if (static_cast<long>(length) != expected) {
    throw InputError(std::string("VAE: ") + what + " have " + std::to_string(length) + " entries, the architecture " +
                     std::to_string(expected));
  }
}

void require_input_width(const VaeArchitecture& architecture, long columns, const char* what) {
  if (columns != architecture.inputs) {
    throw InputError(std::string("VAE data: ") + what + " has " + std::to_string(columns) + " columns, the architecture " +
                     std::to_string(architecture.inputs) + " inputs");
  }
}

void require_input_masks(const VaeArchitecture& architecture, const MaskMatrix& masks) {
  require_input_width(architecture, masks.cols(), "masks");
  for (long k = 0; k < masks.size(); ++k) {
    if (masks.data()[k] > 1) {
      throw InputError("VAE data: mask of sample " + std::to_string(k / masks.cols()) + " at node " +
                       std::to_string(k % masks.cols()) + " is " + std::to_string(masks.data()[k]) + ", expected 0 or 1");
    }
  }
}

void require_input_values(const VaeArchitecture& architecture, const FloatMatrixRM& x, const char* what) {
  const bool unit_range = architecture.likelihood == VaeLikelihood::Bernoulli;
  for (long k = 0; k < x.size(); ++k) {
    const float v = x.data()[k];
    if (!std::isfinite(v) || (unit_range && (v < 0.0f || v > 1.0f))) {
      throw InputError(std::string(what) + ": x of sample " + std::to_string(k / x.cols()) + " at node " +
                       std::to_string(k % x.cols()) + " = " + std::to_string(v) +
                       (unit_range ? " is outside [0, 1] (Bernoulli likelihood)" : " is not finite"));
    }
  }
}

void VaeArchitecture::validate() const {
  if (inputs < 1) throw InputError("VAE architecture: inputs (node count) must be ≥ 1, got " + std::to_string(inputs));
  if (hidden < 1) throw InputError("VAE architecture: hidden must be ≥ 1, got " + std::to_string(hidden));
  if (latent < 1) throw InputError("VAE architecture: latent must be ≥ 1, got " + std::to_string(latent));
  // Counted in double: the sizes may come from a damaged file or a mistyped flag, and their
  // products overflow a long long long before memory runs out.
  const double in = static_cast<double>(inputs), h = static_cast<double>(hidden), d = static_cast<double>(latent);
  const double parameters = (in * h + h) + (h * h + h) + (h * 2 * d + 2 * d) + (d * h + h) + (h * h + h) + (h * in + in);
  if (parameters > static_cast<double>(kMaxVaeParameters)) {
    throw InputError(fmt::format("VAE architecture: {} inputs, hidden {}, latent {} give {:.3g} parameters, more than "
                                 "the {} (2^28) that fit with their gradients and Adam's moments in ~4 GiB",
                                 inputs, hidden, latent, parameters, kMaxVaeParameters));
  }
}

std::string to_string(VaeActivation activation) {
  switch (activation) {
    case VaeActivation::Sigmoid: return "sigmoid";
    case VaeActivation::Elu: return "elu";
    case VaeActivation::Softplus: return "softplus";
  }
  return "?";
}

std::string to_string(VaeLikelihood likelihood) {
  return likelihood == VaeLikelihood::Bernoulli ? "bernoulli" : "gaussian";
}

VaeActivation parse_vae_activation(const std::string& text, const std::string& key) {
  for (VaeActivation a : {VaeActivation::Sigmoid, VaeActivation::Elu, VaeActivation::Softplus}) {
    if (text == to_string(a)) return a;
  }
  throw ConfigError(key + ": unknown activation '" + text + "' (expected sigmoid, elu or softplus)");
}

VaeLikelihood parse_vae_likelihood(const std::string& text, const std::string& key) {
  for (VaeLikelihood l : {VaeLikelihood::Bernoulli, VaeLikelihood::Gaussian}) {
    if (text == to_string(l)) return l;
  }
  throw ConfigError(key + ": unknown likelihood '" + text + "' (expected bernoulli or gaussian)");
}

std::vector<VaeLayer> vae_layers(const VaeArchitecture& a) {
  const long shapes[6][2] = {{a.inputs, a.hidden}, {a.hidden, a.hidden}, {a.hidden, 2 * a.latent},
                             {a.latent, a.hidden}, {a.hidden, a.hidden}, {a.hidden, a.inputs}};
  std::vector<VaeLayer> layers;
  long offset = 0;
  for (const auto& shape : shapes) {
    VaeLayer layer;
    layer.inputs = shape[0];
    layer.outputs = shape[1];
    layer.weight_offset = offset;
    layer.bias_offset = offset + layer.inputs * layer.outputs;
    offset = layer.bias_offset + layer.outputs;
    layers.push_back(layer);
  }
  return layers;
}

std::vector<float> initial_vae_parameters(const VaeArchitecture& architecture, std::uint64_t seed) {
  architecture.validate();
  std::vector<float> parameters(static_cast<size_t>(architecture.parameter_count()), 0.0f);
  const std::vector<VaeLayer> layers = vae_layers(architecture);
  for (size_t l = 0; l < layers.size(); ++l) {
    const VaeLayer& layer = layers[l];
    const double limit = std::sqrt(6.0 / static_cast<double>(layer.inputs + layer.outputs));
    const long count = layer.inputs * layer.outputs;
    for (long k = 0; k < count; ++k) {
      const double u = counter_uniform(seed, l, static_cast<std::uint32_t>(k), 0);
      parameters[static_cast<size_t>(layer.weight_offset + k)] = static_cast<float>((2.0 * u - 1.0) * limit);
    }
  }
  return parameters;
}

FloatMatrixRM VaeNormalisation::to_x(const MatrixRM& theta) const {
  FloatMatrixRM x(theta.rows(), theta.cols());
  for (long k = 0; k < theta.size(); ++k) x.data()[k] = static_cast<float>(to_x(theta.data()[k]));
  return x;
}

MatrixRM VaeNormalisation::to_theta(const FloatMatrixRM& x) const {
  MatrixRM theta(x.rows(), x.cols());
  for (long k = 0; k < x.size(); ++k) theta.data()[k] = to_theta(static_cast<double>(x.data()[k]));
  return theta;
}

vae_math::AdamCoefficients adam_coefficients(const AdamOptions& options, long step) {
  if (step < 1) throw InputError("Adam: step numbers start at 1, got " + std::to_string(step));
  const double t = static_cast<double>(step);
  return {options.learning_rate, options.beta1, options.beta2, options.epsilon,
          1.0 / (1.0 - std::pow(options.beta1, t)), 1.0 / (1.0 - std::pow(options.beta2, t))};
}

BatchLoss VaeEngine::train_epoch(const std::vector<long>& order, long batch, const NoiseKey& first) {
  if (batch < 1) throw InputError("VAE training: batch must be ≥ 1, got " + std::to_string(batch));
  BatchLoss sum;
  std::vector<long> rows;
  rows.reserve(static_cast<size_t>(batch));
  const long count = static_cast<long>(order.size());
  for (long first_row = 0, k = 0; first_row < count; first_row += batch, ++k) {
    rows.assign(order.begin() + first_row, order.begin() + std::min(count, first_row + batch));
    accumulate(sum, train_step(rows, NoiseKey{first.seed, first.stream + static_cast<std::uint64_t>(k)}));
  }
  finish_mean(sum);
  return sum;
}

VaeState initial_vae_state(const VaeArchitecture& architecture, const TrainOptions& options) {
  VaeState state;
  state.architecture = architecture;
  state.options = options;
  state.parameters = initial_vae_parameters(architecture, derive_seed(options.seed, kInitialisation));
  return state;
}

DataSplit split_data(long samples, const TrainOptions& options) {
  if (!(options.validation_fraction >= 0.0 && options.validation_fraction < 1.0)) {
    throw InputError("VAE training: validation_fraction must lie in [0, 1), got " +
                     std::to_string(options.validation_fraction));
  }
  std::vector<long> order(static_cast<size_t>(samples));
  for (long i = 0; i < samples; ++i) order[static_cast<size_t>(i)] = i;
  shuffle(order, derive_seed(options.seed, kSplit), 0);
  const long held_out = std::lround(options.validation_fraction * static_cast<double>(samples));
  DataSplit split;
  split.validation.assign(order.begin(), order.begin() + held_out);
  split.train.assign(order.begin() + held_out, order.end());
  std::sort(split.validation.begin(), split.validation.end());
  std::sort(split.train.begin(), split.train.end());
  return split;
}

void train_vae(VaeEngine& engine, VaeState& state, const EpochCallback& on_epoch) {
  const TrainOptions& options = state.options;
  if (engine.samples() < 1) throw InputError("VAE training: no data loaded into the engine");
  if (!same_architecture(engine.architecture(), state.architecture)) {
    throw InputError("VAE training: the state's architecture differs from the engine's");
  }
  if (options.batch < 1) throw InputError("VAE training: batch must be ≥ 1, got " + std::to_string(options.batch));
  if (state.data_samples != 0 && state.data_samples != engine.samples()) {
    throw InputError("VAE training: the checkpoint was trained on " + std::to_string(state.data_samples) +
                     " samples, the loaded data has " + std::to_string(engine.samples()));
  }
  state.data_samples = engine.samples();
  const DataSplit split = split_data(engine.samples(), options);
  if (split.train.empty()) throw InputError("VAE training: no training samples left after the validation split");

  engine.set_parameters(state.parameters);
  engine.set_optimizer_state(state.adam);
  const std::uint64_t shuffle_seed = derive_seed(options.seed, kShuffle);
  const NoiseKey validation_noise{derive_seed(options.seed, kValidationNoise), 0};
  const std::uint64_t training_noise_seed = derive_seed(options.seed, kTrainingNoise);
  const long train_count = static_cast<long>(split.train.size());
  const long remaining = std::max(0L, options.epochs - state.epoch);
  Progress progress("training the VAE", remaining * train_count, "samples");
  std::vector<long> order;
  for (long epoch = state.epoch + 1; epoch <= options.epochs; ++epoch) {
    const auto start = std::chrono::steady_clock::now();
    order = split.train;
    shuffle(order, shuffle_seed, static_cast<std::uint64_t>(epoch));
    EpochRecord record;
    record.epoch = epoch;
    // Each step's noise stream is the Adam step it takes, so a resumed run draws what an
    // uninterrupted one would.
    record.train = engine.train_epoch(
        order, options.batch, NoiseKey{training_noise_seed, static_cast<std::uint64_t>(engine.optimizer_step() + 1)});
    progress.advance(train_count);
    if (!split.validation.empty()) record.validation = engine.evaluate(split.validation, validation_noise);
    record.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!std::isfinite(record.train.total())) {
      throw InputError("VAE training: the loss became non-finite in epoch " + std::to_string(epoch) +
                       "; lower the learning rate");
    }
    state.parameters = engine.parameters();
    state.adam = engine.optimizer_state();
    state.epoch = epoch;
    state.curve.push_back(record);
    spdlog::info("VAE epoch {}/{}: train {:.4g} (reconstruction {:.4g} + KL {:.4g}), validation {:.4g} "
                 "(reconstruction {:.4g} + KL {:.4g}), {:.1f} s",
                 epoch, options.epochs, record.train.total(), record.train.reconstruction, record.train.kl,
                 record.validation.total(), record.validation.reconstruction, record.validation.kl, record.seconds);
    if (on_epoch) on_epoch(state);
  }
  progress.finish();
}

}  // namespace cardiobo
