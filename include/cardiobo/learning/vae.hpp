#pragma once
/// @file learning/vae.hpp
/// @brief The variational auto-encoder of the paper (docs/vae.md; Kingma & Welling 2014):
///        architecture, flat parameter layout, −ELBO, the backend interface `VaeEngine` (CPU in
///        src/cpu/vae_cpu.cpp; CUDA behind the same interface) and the training loop. The
///        element-wise formulas live in vae_math.hpp, the reparameterisation noise in
///        counter_rng.hpp; docs/vae.md describes all of it.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cardiobo/support/types.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/learning/vae_math.hpp"

namespace cardiobo {

/// @brief Row-major float matrix: samples × features (x, x̂, μ, z, ...).
using FloatMatrixRM = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// @brief Row-major byte matrix: samples × nodes infarct masks (0 healthy, 1 infarct).
/// The largest VAE cardiobo builds: 2²⁸ float32 parameters are 1 GiB, 4 GiB with gradients and
/// Adam's two moments (the paper's network for 1.5 k nodes has 1.8 × 10⁶).
constexpr long kMaxVaeParameters = 1L << 28;

using MaskMatrix = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// @brief Encoder N → H → H → (μ, log σ²) ∈ R^d × R^d, decoder d → H → H → N (the paper's Fig. 1:
///        two hidden layers of 512 on each side, d = 2, sigmoid, Bernoulli).
struct VaeArchitecture {
  long inputs = 0;   ///< N, the heart's node count
  long hidden = 512;
  long latent = 2;   ///< d
  VaeActivation activation = VaeActivation::Sigmoid;
  VaeLikelihood likelihood = VaeLikelihood::Bernoulli;
  /// @brief Length of the flat parameter vector.
  long parameter_count() const;
  /// @brief InputError naming the field unless N, H, d ≥ 1.
  void validate() const;
};

/// @brief The input checks every engine makes (InputError naming @p what): a parameter-shaped
///        vector's length, the data's width (N columns), and x's values (finite, and in [0, 1]
///        under the Bernoulli likelihood).
void require_parameter_length(const VaeArchitecture& architecture, std::size_t length, const char* what);
void require_input_width(const VaeArchitecture& architecture, long columns, const char* what);
void require_input_values(const VaeArchitecture& architecture, const FloatMatrixRM& x, const char* what);
/// @brief The masks' width and values (0 or 1 only).
void require_input_masks(const VaeArchitecture& architecture, const MaskMatrix& masks);

/// @brief "sigmoid" / "elu" / "softplus"; "bernoulli" / "gaussian"; parse_* throw ConfigError
///        naming @p key for anything else.
std::string to_string(VaeActivation activation);
std::string to_string(VaeLikelihood likelihood);
VaeActivation parse_vae_activation(const std::string& text, const std::string& key);
VaeLikelihood parse_vae_likelihood(const std::string& text, const std::string& key);

/// @brief One dense layer's place in the flat parameter vector: the weights W (inputs × outputs,
///        row-major: W(i, o) at weight_offset + i·outputs + o, so that a row-major batch Y = X W)
///        and then the bias b (outputs) at bias_offset = weight_offset + inputs·outputs.
struct VaeLayer {
  long inputs = 0, outputs = 0, weight_offset = 0, bias_offset = 0;
};

/// @brief The six layers in order (encoder 1, 2, head; decoder 1, 2, output), contiguous in the
///        flat vector. The encoder head has 2d outputs: columns 0..d−1 are μ, d..2d−1 log σ².
std::vector<VaeLayer> vae_layers(const VaeArchitecture& architecture);

/// @brief Glorot/Xavier uniform weights U(±√(6/(in + out))) (Glorot & Bengio 2010, the Keras
///        default the authors used) and zero biases; a pure function of @p seed (counter-based, so
///        the same on every platform and backend).
std::vector<float> initial_vae_parameters(const VaeArchitecture& architecture, std::uint64_t seed);

/// @brief θ ↔ x = (θ − θ_healthy)/(θ_infarct − θ_healthy), mapping the two tissue levels to 0 and
///        1 (0.15 and 0.5, the paper's levels), the range a Bernoulli likelihood needs.
struct VaeNormalisation {
  double theta_healthy = 0.15, theta_infarct = 0.5;
  double to_x(double theta) const { return (theta - theta_healthy) / (theta_infarct - theta_healthy); }
  double to_theta(double x) const { return theta_healthy + x * (theta_infarct - theta_healthy); }
  /// @brief Element-wise on a samples × N matrix.
  FloatMatrixRM to_x(const MatrixRM& theta) const;
  MatrixRM to_theta(const FloatMatrixRM& x) const;
};

/// @brief Which reparameterisation noise a pass uses: ε of data sample i, latent component j is
///        counter_normal(seed, stream, i, j) — keyed by the sample's index in the loaded data, not
///        by its place in the batch, so any backend and any batching draws the same ε.
struct NoiseKey {
  std::uint64_t seed = 0;
  std::uint64_t stream = 0;  ///< the training step for train_step; a fixed value for evaluate
};

/// @brief Mean per-sample loss of a set of samples, in nats: −ELBO = reconstruction + KL.
struct BatchLoss {
  double reconstruction = 0.0;  ///< mean −log p(x | z) at the sampled z
  double kl = 0.0;              ///< mean KL(q(z|x) ‖ N(0, I))
  long samples = 0;
  double total() const { return reconstruction + kl; }
};

/// @brief Adam's settings (Kingma & Ba 2015; docs/vae.md: learning rate 1e-3).
struct AdamOptions {
  double learning_rate = 1e-3, beta1 = 0.9, beta2 = 0.999, epsilon = 1e-8;
};

/// @brief The optimiser's state: steps taken and both moment vectors (parameter layout).
struct AdamState {
  long step = 0;
  std::vector<float> first_moment, second_moment;
};

/// @brief The constants of Adam's step number @p step ≥ 1 (bias corrections included).
vae_math::AdamCoefficients adam_coefficients(const AdamOptions& options, long step);

/// @brief The encoder's output for a set of samples (samples × d each).
struct VaeEncoding {
  FloatMatrixRM mean, log_variance;
};

/// @brief A VAE on one backend: parameters, Adam state and the training data stay resident in the
///        backend's memory (on the GPU for CUDA); the host sees only index lists and results.
///        Index lists name rows of the loaded data and must lie in [0, samples()).
class VaeEngine {
 public:
  virtual ~VaeEngine() = default;
  virtual const VaeArchitecture& architecture() const = 0;
  /// @brief "cpu (float32, 2 threads)", "cuda:0 (float32)", ...
  virtual std::string description() const = 0;

  /// @brief Replaces the parameters (flat layout of vae_layers; InputError on a wrong length or a
  ///        non-finite value).
  virtual void set_parameters(const std::vector<float>& parameters) = 0;
  virtual std::vector<float> parameters() const = 0;
  /// @brief Adam's step count and moments, for checkpoints; set_optimizer_state({}) resets them.
  virtual AdamState optimizer_state() const = 0;
  virtual void set_optimizer_state(const AdamState& state) = 0;
  /// @brief Adam steps taken so far (optimizer_state().step without copying the moments).
  virtual long optimizer_step() const = 0;

  /// @brief Keeps a training set resident: masks (0/1, x = mask) or x values (samples × N, in
  ///        [0, 1] for the Bernoulli likelihood). InputError on a wrong width or bad values.
  virtual void load_data(const MaskMatrix& masks) = 0;
  virtual void load_data(const FloatMatrixRM& x) = 0;
  virtual long samples() const = 0;

  /// @brief Forward, backward and one Adam update on the loaded samples @p batch; returns the
  ///        batch's loss at the parameters before the update.
  virtual BatchLoss train_step(const std::vector<long>& batch, const NoiseKey& noise) = 0;
  /// @brief One epoch of training steps: the loaded samples @p order in consecutive batches of
  ///        @p batch rows (the last one shorter), batch k with the noise {first.seed,
  ///        first.stream + k}. Returns the mean per-sample loss over the epoch, each batch at its
  ///        pre-update parameters (the batch means weighted by their sizes). The default takes
  ///        train_step batch by batch; the CUDA engine uploads @p order once and runs every batch
  ///        on the device without a host round trip.
  virtual BatchLoss train_epoch(const std::vector<long>& order, long batch, const NoiseKey& first);
  /// @brief The loss of the loaded samples @p indices (any number; processed in chunks), no update.
  virtual BatchLoss evaluate(const std::vector<long>& indices, const NoiseKey& noise) = 0;
  /// @brief Mean loss over @p batch and its gradient with respect to every parameter, at the
  ///        point @p parameters (not the engine's own; rounded to the engine's precision). For
  ///        finite-difference tests and CPU/GPU parity; touches neither parameters nor Adam.
  virtual BatchLoss loss_and_gradient(const std::vector<long>& batch, const NoiseKey& noise,
                                      const std::vector<double>& parameters, std::vector<double>& gradient) = 0;

  /// @brief q(z|x) of the rows of @p x (samples × N) / of loaded samples.
  virtual VaeEncoding encode(const FloatMatrixRM& x) = 0;
  virtual VaeEncoding encode_loaded(const std::vector<long>& indices) = 0;
  /// @brief The decoder mean x̂(z) of the rows of @p z (samples × d): logistic(logits) for
  ///        Bernoulli, the output itself for Gaussian.
  virtual FloatMatrixRM decode(const FloatMatrixRM& z) = 0;
};

/// @brief The engine on @p device's backend: the CUDA engine (float32 only) on a CUDA device, else
///        the CPU (Eigen) engine, float32 or float64. What the backend lacks follows the policy of
///        make_ensemble_simulator (backend.hpp): the CPU under `--device auto`, else a DeviceError.
std::unique_ptr<VaeEngine> make_vae_engine(const Device& device, const VaeArchitecture& architecture,
                                           Precision precision = Precision::Float32, const AdamOptions& adam = {});

// ---- training -----------------------------------------------------------------------------------

/// @brief Training settings (docs/vae.md: batch 128; the seed authors trained 85 epochs).
struct TrainOptions {
  long epochs = 85;
  long batch = 128;
  double validation_fraction = 0.1;
  std::uint64_t seed = 1;  ///< initialisation, split, epoch order and noise all derive from it
};

/// @brief One epoch of the training curve (epoch counts from 1).
struct EpochRecord {
  long epoch = 0;
  BatchLoss train;       ///< mean over the epoch's batches, each at its pre-update parameters
  BatchLoss validation;  ///< held-out split at the epoch's end, fixed noise (samples = 0: no split)
  double seconds = 0.0;
};

/// @brief Everything a checkpoint needs to resume bit for bit: an epoch's shuffle and each step's
///        noise are pure functions of (seed, epoch) and (seed, Adam step), so no RNG state exists
///        besides these fields.
struct VaeState {
  VaeArchitecture architecture;
  VaeNormalisation normalisation;
  TrainOptions options;
  long data_samples = 0;           ///< rows of the data trained on (0 until training starts)
  std::vector<float> parameters;
  AdamState adam;
  long epoch = 0;                  ///< epochs completed
  std::vector<EpochRecord> curve;  ///< one record per completed epoch
};

/// @brief A fresh state: parameters initialised from options.seed, Adam at step 0.
VaeState initial_vae_state(const VaeArchitecture& architecture, const TrainOptions& options);

/// @brief The held-out rows of a data set of @p samples under @p options: a seeded permutation's
///        first round(fraction · samples) entries, sorted; the rest (sorted) are for training.
struct DataSplit {
  std::vector<long> train, validation;
};
DataSplit split_data(long samples, const TrainOptions& options);

/// @brief Called after each epoch with the updated state (parameters, Adam, epoch, curve).
using EpochCallback = std::function<void(const VaeState&)>;

/// @brief Trains the engine's loaded data from @p state (fresh or a checkpoint) until
///        state.options.epochs, updating @p state after every epoch and then calling @p on_epoch.
///        Epoch e visits the training rows in the order of a shuffle seeded by (seed, e), in
///        batches of options.batch (the last one shorter). Logs each epoch and a progress line
///        with rate and ETA. InputError when the engine holds no data, the architecture differs,
///        or a resumed state was trained on a different number of rows.
void train_vae(VaeEngine& engine, VaeState& state, const EpochCallback& on_epoch = {});

}  // namespace cardiobo
