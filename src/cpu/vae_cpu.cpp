// The CPU VAE engine: a batch is a row-major B × features matrix, so each dense layer is one
// GEMM Y = X W (+ b per row) with W stored in × out row-major exactly as in the flat parameter
// vector (mapped, never copied); Eigen does the GEMMs (with OpenMP threads when allowed), and the
// element-wise steps are the shared formulas of vae_math.hpp. Scalar is float (training) or double
// (the finite-difference tests).

#include <algorithm>
#include <cmath>

#include "cardiobo/support/error.hpp"
#include "cardiobo/backend/seam.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo::cpu {

namespace {

/// Rows per pass of evaluate/encode/decode: bounds the workspace for any data size.
constexpr long kChunkRows = 1024;

/// Element-wise loops run on the OpenMP threads from this many elements on: each element costs
/// an exponential or more (~10 ns), so 32 k of them outweigh a fork–join many times over; below,
/// as in the finite-difference tests, they stay serial.
constexpr long kThreadedElements = 32768;

template <class S>
class CpuVaeEngine final : public VaeEngine {
 public:
  using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using ConstMap = Eigen::Map<const Matrix>;
  using RowVector = Eigen::Matrix<S, 1, Eigen::Dynamic>;

  CpuVaeEngine(const VaeArchitecture& architecture, const AdamOptions& adam)
      : architecture_(architecture), adam_(adam), layers_(vae_layers(architecture)) {
    const auto count = static_cast<size_t>(architecture.parameter_count());
    const std::vector<float> initial = initial_vae_parameters(architecture, 0);
    parameters_.assign(initial.begin(), initial.end());
    gradient_.assign(count, S(0));
    first_moment_.assign(count, S(0));
    second_moment_.assign(count, S(0));
  }

  const VaeArchitecture& architecture() const override { return architecture_; }

  std::string description() const override {
    return std::string("cpu (") + (sizeof(S) == 4 ? "float32" : "float64") + ", " +
           std::to_string(Eigen::nbThreads()) + " threads)";
  }

  void set_parameters(const std::vector<float>& parameters) override {
    require_parameter_length(architecture_, parameters.size(), "parameters");
    for (size_t k = 0; k < parameters.size(); ++k) {
      if (!std::isfinite(parameters[k])) {
        throw InputError("VAE parameters: entry " + std::to_string(k) + " is not finite");
      }
      parameters_[k] = static_cast<S>(parameters[k]);
    }
  }

  std::vector<float> parameters() const override { return to_float(parameters_); }

  AdamState optimizer_state() const override { return {step_, to_float(first_moment_), to_float(second_moment_)}; }

  void set_optimizer_state(const AdamState& state) override {
    if (state.step < 0) throw InputError("Adam state: negative step count " + std::to_string(state.step));
    if (state.step == 0 && state.first_moment.empty() && state.second_moment.empty()) {
      std::fill(first_moment_.begin(), first_moment_.end(), S(0));
      std::fill(second_moment_.begin(), second_moment_.end(), S(0));
    } else {
      require_parameter_length(architecture_, state.first_moment.size(), "Adam first moment");
      require_parameter_length(architecture_, state.second_moment.size(), "Adam second moment");
      first_moment_.assign(state.first_moment.begin(), state.first_moment.end());
      second_moment_.assign(state.second_moment.begin(), state.second_moment.end());
    }
    step_ = state.step;
  }

  long optimizer_step() const override { return step_; }

  void load_data(const MaskMatrix& masks) override {
    require_input_masks(architecture_, masks);
    masks_ = masks;
    values_.resize(0, 0);
  }

  void load_data(const FloatMatrixRM& x) override {
    require_input_width(architecture_, x.cols(), "x");
    require_input_values(architecture_, x, "VAE data");
    values_ = x;
    masks_.resize(0, 0);
  }

  long samples() const override { return masks_.size() > 0 ? masks_.rows() : values_.rows(); }

  BatchLoss train_step(const std::vector<long>& batch, const NoiseKey& noise) override {
    const BatchLoss loss = pass(parameters_.data(), batch, noise, gradient_.data());
    ++step_;
    const vae_math::AdamCoefficients c = adam_coefficients(adam_, step_);
    const long count = static_cast<long>(parameters_.size());
    S* p = parameters_.data();
    S* m = first_moment_.data();
    S* v = second_moment_.data();
    const S* g = gradient_.data();
#pragma omp parallel for simd schedule(static) if (count >= kThreadedElements)
    for (long k = 0; k < count; ++k) vae_math::adam_update(p[k], m[k], v[k], g[k], c);
    return loss;
  }

  BatchLoss evaluate(const std::vector<long>& indices, const NoiseKey& noise) override {
    BatchLoss sum;
    std::vector<long> chunk;
    for (size_t first = 0; first < indices.size(); first += kChunkRows) {
      chunk.assign(indices.begin() + static_cast<long>(first),
                   indices.begin() + static_cast<long>(std::min(indices.size(), first + kChunkRows)));
      const BatchLoss part = pass(parameters_.data(), chunk, noise, nullptr);
      sum.reconstruction += part.reconstruction * part.samples;
      sum.kl += part.kl * part.samples;
      sum.samples += part.samples;
    }
    if (sum.samples > 0) sum.reconstruction /= sum.samples, sum.kl /= sum.samples;
    return sum;
  }

  BatchLoss loss_and_gradient(const std::vector<long>& batch, const NoiseKey& noise,
                              const std::vector<double>& parameters, std::vector<double>& gradient) override {
    require_parameter_length(architecture_, parameters.size(), "parameters");
    const std::vector<S> point(parameters.begin(), parameters.end());
    std::vector<S> g(point.size());
    const BatchLoss loss = pass(point.data(), batch, noise, g.data());
    gradient.assign(g.begin(), g.end());
    return loss;
  }

  VaeEncoding encode(const FloatMatrixRM& x) override {
    require_input_width(architecture_, x.cols(), "encode: x");
    require_input_values(architecture_, x, "encode");
    VaeEncoding encoding;
    const long d = architecture_.latent;
    encoding.mean.resize(x.rows(), d);
    encoding.log_variance.resize(x.rows(), d);
    for (long first = 0; first < x.rows(); first += kChunkRows) {
      const long rows = std::min(kChunkRows, x.rows() - first);
      work_.x = x.middleRows(first, rows).template cast<S>();
      encoder_forward(parameters_.data());
      encoding.mean.middleRows(first, rows) = work_.head.leftCols(d).template cast<float>();
      encoding.log_variance.middleRows(first, rows) = work_.head.rightCols(d).template cast<float>();
    }
    return encoding;
  }

  VaeEncoding encode_loaded(const std::vector<long>& indices) override {
    VaeEncoding encoding;
    const long d = architecture_.latent, total = static_cast<long>(indices.size());
    encoding.mean.resize(total, d);
    encoding.log_variance.resize(total, d);
    std::vector<long> chunk;
    for (long first = 0; first < total; first += kChunkRows) {
      const long rows = std::min(kChunkRows, total - first);
      chunk.assign(indices.begin() + first, indices.begin() + first + rows);
      gather(chunk);
      encoder_forward(parameters_.data());
      encoding.mean.middleRows(first, rows) = work_.head.leftCols(d).template cast<float>();
      encoding.log_variance.middleRows(first, rows) = work_.head.rightCols(d).template cast<float>();
    }
    return encoding;
  }

  FloatMatrixRM decode(const FloatMatrixRM& z) override {
    if (z.cols() != architecture_.latent) {
      throw InputError("decode: z has " + std::to_string(z.cols()) + " columns, the latent space has " +
                       std::to_string(architecture_.latent) + " dimensions");
    }
    if (!z.allFinite()) throw InputError("decode: z has a non-finite value");
    FloatMatrixRM mean(z.rows(), architecture_.inputs);
    for (long first = 0; first < z.rows(); first += kChunkRows) {
      const long rows = std::min(kChunkRows, z.rows() - first);
      work_.z = z.middleRows(first, rows).template cast<S>();
      decoder_forward(parameters_.data());
      if (architecture_.likelihood == VaeLikelihood::Bernoulli) {
        for (long k = 0; k < work_.out.size(); ++k) work_.out.data()[k] = vae_math::logistic(work_.out.data()[k]);
      }
      mean.middleRows(first, rows) = work_.out.template cast<float>();
    }
    return mean;
  }

 private:
  /// One batch's activations (kept for the backward pass) and the gradients flowing back.
  struct Workspace {
    Matrix x, h1, h2, head, epsilon, z, g1, g2, out;  // out: logits (Bernoulli) or mean (Gaussian)
    Matrix d_out, d_g2, d_g1, d_z, d_head, d_h2, d_h1;
  };

  ConstMap weights(const S* p, int l) const {
    return ConstMap(p + layers_[l].weight_offset, layers_[l].inputs, layers_[l].outputs);
  }
  Eigen::Map<const RowVector> bias(const S* p, int l) const {
    return Eigen::Map<const RowVector>(p + layers_[l].bias_offset, layers_[l].outputs);
  }

  /// y = act(x W_l + b_l), or without the activation for the encoder head and the output layer.
  void dense(const S* p, int l, const Matrix& x, Matrix& y, bool activated) const {
    y.noalias() = x * weights(p, l);
    y.rowwise() += bias(p, l);
    if (!activated) return;
    S* v = y.data();
    const long n = y.size();
    const bool threaded = n >= kThreadedElements;
    switch (architecture_.activation) {
      case VaeActivation::Sigmoid:
#pragma omp parallel for schedule(static) if (threaded)
        for (long k = 0; k < n; ++k) v[k] = vae_math::activate(VaeActivation::Sigmoid, v[k]);
        break;
      case VaeActivation::Elu:
#pragma omp parallel for schedule(static) if (threaded)
        for (long k = 0; k < n; ++k) v[k] = vae_math::activate(VaeActivation::Elu, v[k]);
        break;
      case VaeActivation::Softplus:
#pragma omp parallel for schedule(static) if (threaded)
        for (long k = 0; k < n; ++k) v[k] = vae_math::activate(VaeActivation::Softplus, v[k]);
        break;
    }
  }

  /// d ← (d_next W_lᵀ) ⊙ act'(y), y the stored output of the layer below.
  void back_through(const S* p, int l, const Matrix& d_next, const Matrix& y, Matrix& d) const {
    d.noalias() = d_next * weights(p, l).transpose();
    const VaeActivation kind = architecture_.activation;
    S* dv = d.data();
    const S* yv = y.data();
    const long n = d.size();
#pragma omp parallel for simd schedule(static) if (n >= kThreadedElements)
    for (long k = 0; k < n; ++k) dv[k] *= vae_math::activation_slope(kind, yv[k]);
  }

  /// ∂L/∂W_l = inputᵀ d, ∂L/∂b_l = Σ_rows d, written into the flat gradient. The bias sums run
  /// row after row for every column: Eigen's colwise().sum() into a destination of arbitrary
  /// alignment sums the peeled columns in another order than the vectorised ones, which made the
  /// result depend on the heap address of the gradient (and broke bit-exact resumption).
  void layer_gradient(S* g, int l, const Matrix& input, const Matrix& d) const {
    const long outputs = layers_[l].outputs;
    Eigen::Map<Matrix>(g + layers_[l].weight_offset, layers_[l].inputs, outputs).noalias() = input.transpose() * d;
    S* bias_gradient = g + layers_[l].bias_offset;
    const S* row = d.data();
    for (long o = 0; o < outputs; ++o) bias_gradient[o] = row[o];
    for (long r = 1; r < d.rows(); ++r) {
      row = d.data() + r * outputs;
      for (long o = 0; o < outputs; ++o) bias_gradient[o] += row[o];
    }
  }

  void encoder_forward(const S* p) {
    dense(p, 0, work_.x, work_.h1, true);
    dense(p, 1, work_.h1, work_.h2, true);
    dense(p, 2, work_.h2, work_.head, false);
  }

  void decoder_forward(const S* p) {
    dense(p, 3, work_.z, work_.g1, true);
    dense(p, 4, work_.g1, work_.g2, true);
    dense(p, 5, work_.g2, work_.out, false);
  }

  /// Loss of @p batch at parameters @p p (mean over the batch); with @p g, also its gradient.
  BatchLoss pass(const S* p, const std::vector<long>& batch, const NoiseKey& noise, S* g) {
    if (batch.empty()) throw InputError("VAE: empty batch");
    gather(batch);
    encoder_forward(p);
    // Reparameterisation z = μ + σ ε, σ = exp(½ log σ²) (Kingma & Welling 2014, §2.4).
    const long rows = static_cast<long>(batch.size()), d = architecture_.latent;
    work_.epsilon.resize(rows, d);
    work_.z.resize(rows, d);
    double kl = 0.0;
    for (long i = 0; i < rows; ++i) {
      const auto sample = static_cast<std::uint32_t>(batch[static_cast<size_t>(i)]);
      for (long j = 0; j < d; ++j) {
        const S mean = work_.head(i, j), log_variance = work_.head(i, d + j);
        const S eps = static_cast<S>(counter_normal(noise.seed, noise.stream, sample, static_cast<std::uint32_t>(j)));
        work_.epsilon(i, j) = eps;
        work_.z(i, j) = mean + vae_math::exp_of(S(0.5) * log_variance) * eps;
        kl += vae_math::kl_term(mean, log_variance);
      }
    }
    decoder_forward(p);
    const double reconstruction = reconstruction_and_slope(rows, g != nullptr);
    BatchLoss loss;
    loss.samples = rows;
    loss.reconstruction = reconstruction / rows;
    loss.kl = kl / rows;
    if (g != nullptr) backward(p, g, rows);
    return loss;
  }

  /// Σ over the batch of −log p(x | z) from work_.out; with @p slopes also work_.d_out = its
  /// derivative by the output divided by the batch size (the start of the backward pass). Rows
  /// are summed in order after the (threaded) per-row sums, so the result is the same for any
  /// thread count.
  double reconstruction_and_slope(long rows, bool slopes) {
    const long n = architecture_.inputs;
    const bool bernoulli = architecture_.likelihood == VaeLikelihood::Bernoulli;
    const S scale = S(1) / static_cast<S>(rows);
    if (slopes) work_.d_out.resize(rows, n);
    row_sums_.resize(static_cast<size_t>(rows));
    const S* out = work_.out.data();
    const S* x = work_.x.data();
    S* d = slopes ? work_.d_out.data() : nullptr;
    double* row_sum = row_sums_.data();
#pragma omp parallel for schedule(static) if (rows * n >= kThreadedElements)
    for (long i = 0; i < rows; ++i) {
      double sum = 0.0;
      for (long k = i * n; k < (i + 1) * n; ++k) {
        if (bernoulli) {
          S slope;
          sum += vae_math::bernoulli_nll_with_slope(out[k], x[k], slope);
          if (d != nullptr) d[k] = scale * slope;
        } else {
          sum += vae_math::gaussian_nll(out[k], x[k]);
          if (d != nullptr) d[k] = scale * (out[k] - x[k]);
        }
      }
      row_sum[i] = sum;
    }
    double total = 0.0;
    for (long i = 0; i < rows; ++i) total += row_sum[i];
    return total;
  }

  /// Backpropagation of the batch-mean −ELBO through decoder, reparameterisation and encoder,
  /// from work_.d_out (set by reconstruction_and_slope).
  void backward(const S* p, S* g, long rows) {
    Workspace& w = work_;
    const S scale = S(1) / static_cast<S>(rows);
    layer_gradient(g, 5, w.g2, w.d_out);
    back_through(p, 5, w.d_out, w.g2, w.d_g2);
    layer_gradient(g, 4, w.g1, w.d_g2);
    back_through(p, 4, w.d_g2, w.g1, w.d_g1);
    layer_gradient(g, 3, w.z, w.d_g1);
    w.d_z.noalias() = w.d_g1 * weights(p, 3).transpose();
    // z = μ + e^{½ log σ²} ε: ∂z/∂μ = 1, ∂z/∂log σ² = ½ σ ε; KL adds μ and ½(σ² − 1).
    const long d = architecture_.latent;
    w.d_head.resize(rows, 2 * d);
    for (long i = 0; i < rows; ++i) {
      for (long j = 0; j < d; ++j) {
        const S mean = w.head(i, j), log_variance = w.head(i, d + j);
        const S sigma = vae_math::exp_of(S(0.5) * log_variance);
        w.d_head(i, j) = w.d_z(i, j) + scale * mean;
        w.d_head(i, d + j) =
            vae_math::mul_add(w.d_z(i, j) * S(0.5) * sigma, w.epsilon(i, j), scale * S(0.5) * (sigma * sigma - S(1)));
      }
    }
    layer_gradient(g, 2, w.h2, w.d_head);
    back_through(p, 2, w.d_head, w.h2, w.d_h2);
    layer_gradient(g, 1, w.h1, w.d_h2);
    back_through(p, 1, w.d_h2, w.h1, w.d_h1);
    layer_gradient(g, 0, w.x, w.d_h1);
  }

  /// work_.x ← the loaded rows @p batch as Scalar.
  void gather(const std::vector<long>& batch) {
    const long n = architecture_.inputs, total = samples();
    if (total == 0) throw InputError("VAE: no data loaded");
    work_.x.resize(static_cast<long>(batch.size()), n);
    for (size_t i = 0; i < batch.size(); ++i) {
      const long row = batch[i];
      if (row < 0 || row >= total) {
        throw InputError("VAE: sample index " + std::to_string(row) + " outside the loaded data (0.." +
                         std::to_string(total - 1) + ")");
      }
      S* dst = work_.x.data() + static_cast<long>(i) * n;
      if (masks_.size() > 0) {
        const std::uint8_t* src = masks_.data() + row * n;
        for (long k = 0; k < n; ++k) dst[k] = static_cast<S>(src[k]);
      } else {
        const float* src = values_.data() + row * n;
        for (long k = 0; k < n; ++k) dst[k] = static_cast<S>(src[k]);
      }
    }
  }

  static std::vector<float> to_float(const std::vector<S>& v) { return std::vector<float>(v.begin(), v.end()); }

  VaeArchitecture architecture_;
  AdamOptions adam_;
  std::vector<VaeLayer> layers_;
  std::vector<S> parameters_, gradient_, first_moment_, second_moment_;
  long step_ = 0;
  MaskMatrix masks_;
  FloatMatrixRM values_;
  Workspace work_;
  std::vector<double> row_sums_;
};

}  // namespace

std::unique_ptr<VaeEngine> make_vae_engine(const VaeArchitecture& architecture, Precision precision,
                                           const AdamOptions& adam, int) {
  architecture.validate();
  if (precision == Precision::Float64) return std::make_unique<CpuVaeEngine<double>>(architecture, adam);
  return std::make_unique<CpuVaeEngine<float>>(architecture, adam);
}

}  // namespace cardiobo::cpu
