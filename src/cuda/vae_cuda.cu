// The CUDA VAE engine: the CPU engine's maths (src/cpu/vae_cpu.cpp, the oracle of
// tests/cuda/test_vae_parity.cpp) in float32 on a GPU (docs/vae.md).
//
// Layout. A batch is a row-major B × features array, exactly as on the CPU, and the weights stay
// in the flat parameter vector (W inputs × outputs, row-major). cuBLAS is column-major, and a
// row-major r × c array is the column-major cᵀ-shaped array of its transpose, so with every array
// used as stored:
//   forward       Y  = X W    ⇔  Yᵀ  = Wᵀ Xᵀ : gemm(N, N, m = out, n = B,  k = in)
//   input grad    dX = dY Wᵀ  ⇔  dXᵀ = W dYᵀ : gemm(T, N, m = in,  n = B,  k = out)
//   weight grad   dW = Xᵀ dY  ⇔  dWᵀ = dYᵀ X : gemm(N, T, m = out, n = in, k = B)
// (leading dimensions: the row length of each stored array). Nothing is ever transposed in
// memory; only cuBLAS's operation flags change.
//
// Kernels (vae_kernels.cuh). Between the GEMMs, fused element-wise kernels apply the formulas of
// vae_math.hpp: bias + activation (forward), the reparameterisation with counter_normal and the
// KL per row, bias + reconstruction loss per row and its slope, activation slope × incoming
// gradient with the bias gradient (column sums), the latent head's gradient, one Adam kernel over
// the flat vector and one kernel that reduces the batch's losses. Every sum is taken in a fixed
// order (no atomics), so results are bit-reproducible on a given GPU and cuBLAS version, which is
// what exact resumption needs.
//
// Time. A training step at batch 128 is 17 GEMMs and 15 kernels of a few microseconds each, so
// launch latency would rival the arithmetic: one full-batch step is captured once in a CUDA graph
// and replayed for every batch of an epoch. The kernels find the batch in a device cursor (which
// rows of the uploaded epoch order, the noise stream, the Adam constants, the loss slot) that the
// step's last kernel advances; an epoch is one upload of its order and Adam constants, one graph
// launch per full batch, the short last batch launched directly, and one download of the losses.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "cardiobo/backend/seam.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/learning/vae.hpp"
#include "cardiobo/learning/vae_math.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_buffer.hpp"
#include "cuda/vae_kernels.cuh"

namespace cardiobo::cuda {

namespace {

using namespace vae_detail;

// ---- the engine -----------------------------------------------------------------------------------

/// Makes @p ordinal the current device before any other member is built on it.
struct DeviceSelection {
  explicit DeviceSelection(int device) : ordinal(device) { CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal)); }
  int ordinal;
};

template <class T>
void upload_async(T* destination, const T* source, std::size_t count, cudaStream_t stream) {
  if (count > 0) CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(destination, source, count * sizeof(T), cudaMemcpyHostToDevice, stream));
}

template <class T>
void download_async(T* destination, const T* source, std::size_t count, cudaStream_t stream) {
  if (count > 0) CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(destination, source, count * sizeof(T), cudaMemcpyDeviceToHost, stream));
}

/// A device buffer that grows (never shrinks) to the largest count asked for; reports a move.
template <class T>
bool reserve(DeviceBuffer<T>& buffer, std::size_t count) {
  if (buffer.size() >= count) return false;
  buffer = DeviceBuffer<T>(count);
  return true;
}

class CudaVaeEngine final : public VaeEngine {
 public:
  CudaVaeEngine(const VaeArchitecture& architecture, const AdamOptions& adam, int ordinal)
      : device_(ordinal), architecture_(architecture), adam_(adam), layers_(vae_layers(architecture)) {
    const auto count = static_cast<std::size_t>(architecture.parameter_count());
    parameters_ = DeviceBuffer<float>(initial_vae_parameters(architecture, 0));
    gradient_ = DeviceBuffer<float>(count);
    first_moment_ = DeviceBuffer<float>(count);
    second_moment_ = DeviceBuffer<float>(count);
    train_cursor_ = DeviceBuffer<PassCursor>(1);
    aux_cursor_ = DeviceBuffer<PassCursor>(1);
    blas_workspace_ = DeviceBuffer<unsigned char>(kBlasWorkspaceBytes);
    CARDIOBO_CUBLAS_CHECK(cublasSetStream(blas_.get(), stream_.get()));
    CARDIOBO_CUBLAS_CHECK(cublasSetWorkspace(blas_.get(), blas_workspace_.data(), blas_workspace_.size()));
    // Full float32 GEMMs: the default math mode never uses TF32 tensor cores (those would need
    // CUBLAS_TF32_TENSOR_OP_MATH) — the arithmetic of the CPU engine and of the PyTorch reference.
    CARDIOBO_CUBLAS_CHECK(cublasSetMathMode(blas_.get(), CUBLAS_DEFAULT_MATH));
    // On the engine's stream: a plain cudaMemset runs on the legacy stream, which a non-blocking
    // stream does not wait for.
    CARDIOBO_CUDA_CHECK(cudaMemsetAsync(first_moment_.data(), 0, count * sizeof(float), stream_.get()));
    CARDIOBO_CUDA_CHECK(cudaMemsetAsync(second_moment_.data(), 0, count * sizeof(float), stream_.get()));
    synchronise();
    cudaDeviceProp properties{};
    CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal));
    name_ = properties.name;
  }

  const VaeArchitecture& architecture() const override { return architecture_; }

  std::string description() const override {
    return "cuda:" + std::to_string(device_.ordinal) + " (" + name_ + ", float32)";
  }

  void set_parameters(const std::vector<float>& parameters) override {
    require_parameter_length(architecture_, parameters.size(), "parameters");
    for (size_t k = 0; k < parameters.size(); ++k) {
      if (!std::isfinite(parameters[k])) throw InputError("VAE parameters: entry " + std::to_string(k) + " is not finite");
    }
    select();
    upload_async(parameters_.data(), parameters.data(), parameters.size(), stream_.get());
    synchronise();
  }

  std::vector<float> parameters() const override { return download(parameters_); }

  AdamState optimizer_state() const override { return {step_, download(first_moment_), download(second_moment_)}; }

  void set_optimizer_state(const AdamState& state) override {
    if (state.step < 0) throw InputError("Adam state: negative step count " + std::to_string(state.step));
    select();
    const std::size_t count = parameters_.size();
    if (state.step == 0 && state.first_moment.empty() && state.second_moment.empty()) {
      CARDIOBO_CUDA_CHECK(cudaMemsetAsync(first_moment_.data(), 0, count * sizeof(float), stream_.get()));
      CARDIOBO_CUDA_CHECK(cudaMemsetAsync(second_moment_.data(), 0, count * sizeof(float), stream_.get()));
    } else {
      require_parameter_length(architecture_, state.first_moment.size(), "Adam first moment");
      require_parameter_length(architecture_, state.second_moment.size(), "Adam second moment");
      upload_async(first_moment_.data(), state.first_moment.data(), count, stream_.get());
      upload_async(second_moment_.data(), state.second_moment.data(), count, stream_.get());
    }
    synchronise();
    step_ = state.step;
  }

  long optimizer_step() const override { return step_; }

  void load_data(const MaskMatrix& masks) override {
    require_input_masks(architecture_, masks);
    check_rows(masks.rows());
    select();
    graph_ = CudaGraphExec();  // it read the old data
    graph_rows_ = 0;
    values_ = DeviceBuffer<float>();
    masks_ = DeviceBuffer<std::uint8_t>(static_cast<std::size_t>(masks.size()));
    upload_async(masks_.data(), masks.data(), masks_.size(), stream_.get());
    synchronise();
    samples_ = masks.rows();
  }

  void load_data(const FloatMatrixRM& x) override {
    require_input_width(architecture_, x.cols(), "x");
    require_input_values(architecture_, x, "VAE data");
    check_rows(x.rows());
    select();
    graph_ = CudaGraphExec();
    graph_rows_ = 0;
    masks_ = DeviceBuffer<std::uint8_t>();
    values_ = DeviceBuffer<float>(static_cast<std::size_t>(x.size()));
    upload_async(values_.data(), x.data(), values_.size(), stream_.get());
    synchronise();
    samples_ = x.rows();
  }

  long samples() const override { return samples_; }

  BatchLoss train_step(const std::vector<long>& batch, const NoiseKey& noise) override {
    if (batch.empty()) throw InputError("VAE: empty batch");
    check_indices(batch);
    select();
    const auto rows = static_cast<int>(batch.size());
    reserve_rows(rows);
    upload_indices(batch);
    const vae_math::AdamCoefficients c = adam_coefficients(adam_, step_ + 1);
    reserve(aux_adam_, 1);
    upload_async(aux_adam_.data(), &c, 1, stream_.get());
    reserve(aux_losses_, 2);
    set_cursor(aux_cursor_, PassCursor{aux_order_.data(), 0, noise.seed, noise.stream, 0, aux_adam_.data(),
                                       aux_losses_.data(), 0});
    enqueue_training_step(rows, aux_cursor_.data());
    double sums[2];
    download_async(sums, aux_losses_.data(), 2, stream_.get());
    synchronise();
    ++step_;
    return mean_loss(sums, rows);
  }

  BatchLoss train_epoch(const std::vector<long>& order, long batch, const NoiseKey& first) override {
    if (batch < 1) throw InputError("VAE training: batch must be ≥ 1, got " + std::to_string(batch));
    if (order.empty()) return {};
    check_indices(order);
    select();
    const long count = static_cast<long>(order.size());
    const long batches = (count + batch - 1) / batch, full = count / batch, tail = count % batch;
    reserve_rows(std::min(batch, count));
    // A graph holds the addresses of the epoch buffers; reallocating one voids it.
    const std::vector<int> indices(order.begin(), order.end());
    bool moved = reserve(epoch_order_, indices.size());
    std::vector<vae_math::AdamCoefficients> coefficients(static_cast<size_t>(batches));
    for (long k = 0; k < batches; ++k) coefficients[static_cast<size_t>(k)] = adam_coefficients(adam_, step_ + 1 + k);
    moved |= reserve(epoch_adam_, coefficients.size());
    moved |= reserve(epoch_losses_, 2 * static_cast<std::size_t>(batches));
    if (moved) graph_ = CudaGraphExec(), graph_rows_ = 0;
    upload_async(epoch_order_.data(), indices.data(), indices.size(), stream_.get());
    upload_async(epoch_adam_.data(), coefficients.data(), coefficients.size(), stream_.get());
    set_cursor(train_cursor_, PassCursor{epoch_order_.data(), batch, first.seed, first.stream, 1, epoch_adam_.data(),
                                         epoch_losses_.data(), 0});
    if (full > 0) {
      const CudaGraphExec& step = training_graph(static_cast<int>(batch));
      for (long k = 0; k < full; ++k) step.launch(stream_.get());
    }
    if (tail > 0) enqueue_training_step(static_cast<int>(tail), train_cursor_.data());
    std::vector<double> sums(2 * static_cast<size_t>(batches));
    download_async(sums.data(), epoch_losses_.data(), sums.size(), stream_.get());
    synchronise();
    step_ += batches;
    // The same accumulation as the default (batch by batch) train_epoch.
    BatchLoss total;
    for (long k = 0; k < batches; ++k) {
      const BatchLoss part = mean_loss(&sums[2 * static_cast<size_t>(k)], static_cast<int>(std::min(batch, count - k * batch)));
      total.reconstruction += part.reconstruction * part.samples;
      total.kl += part.kl * part.samples;
      total.samples += part.samples;
    }
    total.reconstruction /= total.samples;
    total.kl /= total.samples;
    return total;
  }

  BatchLoss evaluate(const std::vector<long>& indices, const NoiseKey& noise) override {
    BatchLoss sum;
    if (indices.empty()) return sum;
    check_indices(indices);
    select();
    const long total = static_cast<long>(indices.size());
    const long chunks = (total + kChunkRows - 1) / kChunkRows;
    reserve_rows(std::min(total, kChunkRows));
    upload_indices(indices);
    reserve(aux_losses_, 2 * static_cast<std::size_t>(chunks));
    set_cursor(aux_cursor_, PassCursor{aux_order_.data(), kChunkRows, noise.seed, noise.stream, 0, nullptr,
                                       aux_losses_.data(), 0});
    for (long c = 0; c < chunks; ++c) {
      const auto rows = static_cast<int>(std::min(kChunkRows, total - c * kChunkRows));
      enqueue_loss(parameters_.data(), nullptr, rows, aux_cursor_.data());
      finish(rows, aux_cursor_.data());
    }
    std::vector<double> sums(2 * static_cast<size_t>(chunks));
    download_async(sums.data(), aux_losses_.data(), sums.size(), stream_.get());
    synchronise();
    for (long c = 0; c < chunks; ++c) {
      const BatchLoss part = mean_loss(&sums[2 * static_cast<size_t>(c)],
                                       static_cast<int>(std::min(kChunkRows, total - c * kChunkRows)));
      sum.reconstruction += part.reconstruction * part.samples;
      sum.kl += part.kl * part.samples;
      sum.samples += part.samples;
    }
    sum.reconstruction /= sum.samples, sum.kl /= sum.samples;
    return sum;
  }

  BatchLoss loss_and_gradient(const std::vector<long>& batch, const NoiseKey& noise,
                              const std::vector<double>& parameters, std::vector<double>& gradient) override {
    require_parameter_length(architecture_, parameters.size(), "parameters");
    if (batch.empty()) throw InputError("VAE: empty batch");
    check_indices(batch);
    select();
    const auto rows = static_cast<int>(batch.size());
    reserve_rows(rows);
    const std::vector<float> point(parameters.begin(), parameters.end());
    reserve(point_, point.size());
    upload_async(point_.data(), point.data(), point.size(), stream_.get());
    upload_indices(batch);
    reserve(aux_losses_, 2);
    set_cursor(aux_cursor_, PassCursor{aux_order_.data(), 0, noise.seed, noise.stream, 0, nullptr, aux_losses_.data(), 0});
    enqueue_loss(point_.data(), gradient_.data(), rows, aux_cursor_.data());
    finish(rows, aux_cursor_.data());
    std::vector<float> g(point.size());
    double sums[2];
    download_async(g.data(), gradient_.data(), g.size(), stream_.get());
    download_async(sums, aux_losses_.data(), 2, stream_.get());
    synchronise();
    gradient.assign(g.begin(), g.end());
    return mean_loss(sums, rows);
  }

  VaeEncoding encode(const FloatMatrixRM& x) override {
    require_input_width(architecture_, x.cols(), "encode: x");
    require_input_values(architecture_, x, "encode");
    select();
    return encode_rows(x.rows(), [&](long first, long rows) {
      upload_async(work_.x.data(), x.data() + first * x.cols(), static_cast<std::size_t>(rows * x.cols()), stream_.get());
    });
  }

  VaeEncoding encode_loaded(const std::vector<long>& indices) override {
    check_indices(indices);
    select();
    upload_indices(indices);
    return encode_rows(static_cast<long>(indices.size()), [&](long first, long rows) {
      set_cursor(aux_cursor_, PassCursor{aux_order_.data() + first, 0, 0, 0, 0, nullptr, nullptr, 0});
      gather(static_cast<int>(rows), aux_cursor_.data());
    });
  }

  FloatMatrixRM decode(const FloatMatrixRM& z) override {
    if (z.cols() != architecture_.latent) {
      throw InputError("decode: z has " + std::to_string(z.cols()) + " columns, the latent space has " +
                       std::to_string(architecture_.latent) + " dimensions");
    }
    if (!z.allFinite()) throw InputError("decode: z has a non-finite value");
    select();
    const long n = architecture_.inputs;
    FloatMatrixRM mean(z.rows(), n);
    reserve_rows(std::min(std::max(z.rows(), 1L), kChunkRows));
    for (long first = 0; first < z.rows(); first += kChunkRows) {
      const long rows = std::min(kChunkRows, z.rows() - first);
      upload_async(work_.z.data(), z.data() + first * z.cols(), static_cast<std::size_t>(rows * z.cols()), stream_.get());
      const float* p = parameters_.data();
      dense(p, 3, work_.z.data(), work_.g1.data(), static_cast<int>(rows), hidden_epilogue());
      dense(p, 4, work_.g1.data(), work_.g2.data(), static_cast<int>(rows), hidden_epilogue());
      dense(p, 5, work_.g2.data(), work_.out.data(), static_cast<int>(rows),
            architecture_.likelihood == VaeLikelihood::Bernoulli ? Epilogue::Sigmoid : Epilogue::Identity);
      download_async(mean.data() + first * n, work_.out.data(), static_cast<std::size_t>(rows * n), stream_.get());
    }
    synchronise();
    return mean;
  }

 private:
  /// One pass's activations (kept for the backward pass) and the gradients flowing back, for up
  /// to `rows_` rows; d_a and d_b alternate down the hidden layers.
  struct Workspace {
    DeviceBuffer<float> x, h1, h2, head, epsilon, z, g1, g2, out, d_out, d_a, d_b, d_z, d_head;
    DeviceBuffer<double> row_reconstruction, row_kl;
  };

  void select() const { CARDIOBO_CUDA_CHECK(cudaSetDevice(device_.ordinal)); }
  void synchronise() const { CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get())); }

  std::vector<float> download(const DeviceBuffer<float>& buffer) const {
    select();
    std::vector<float> host(buffer.size());
    download_async(host.data(), buffer.data(), host.size(), stream_.get());
    synchronise();
    return host;
  }

  void set_cursor(DeviceBuffer<PassCursor>& cursor, const PassCursor& value) {
    upload_async(cursor.data(), &value, 1, stream_.get());
  }

  void upload_indices(const std::vector<long>& indices) {
    const std::vector<int> narrow(indices.begin(), indices.end());
    reserve(aux_order_, narrow.size());
    upload_async(aux_order_.data(), narrow.data(), narrow.size(), stream_.get());
  }

  /// The workspace for @p rows rows (at least kChunkRows, so that batches up to that size and every
  /// chunked pass share one allocation); growing it voids the captured graph.
  void reserve_rows(long rows) {
    if (rows <= rows_) return;
    const long r = std::max(rows, kChunkRows), n = architecture_.inputs, h = architecture_.hidden,
               d = architecture_.latent;
    auto buffer = [&](long width) { return DeviceBuffer<float>(static_cast<std::size_t>(r * width)); };
    work_ = Workspace{};  // free the old one first
    work_.x = buffer(n), work_.h1 = buffer(h), work_.h2 = buffer(h), work_.head = buffer(2 * d);
    work_.epsilon = buffer(d), work_.z = buffer(d), work_.g1 = buffer(h), work_.g2 = buffer(h), work_.out = buffer(n);
    work_.d_out = buffer(n), work_.d_a = buffer(h), work_.d_b = buffer(h), work_.d_z = buffer(d);
    work_.d_head = buffer(2 * d);
    work_.row_reconstruction = DeviceBuffer<double>(static_cast<std::size_t>(r));
    work_.row_kl = DeviceBuffer<double>(static_cast<std::size_t>(r));
    rows_ = r;
    graph_ = CudaGraphExec();
    graph_rows_ = 0;
  }

  Epilogue hidden_epilogue() const { return epilogue_of(architecture_.activation); }

  // ---- GEMMs (see the layout note at the top) ----

  void gemm_forward(const float* p, int l, const float* in, float* out, int rows) {
    const VaeLayer& layer = layers_[static_cast<size_t>(l)];
    const float one = 1.0f, zero = 0.0f;
    const int o = static_cast<int>(layer.outputs), i = static_cast<int>(layer.inputs);
    CARDIOBO_CUBLAS_CHECK(cublasSgemm(blas_.get(), CUBLAS_OP_N, CUBLAS_OP_N, o, rows, i, &one, p + layer.weight_offset, o, in,
                                      i, &zero, out, o));
  }

  void gemm_input_gradient(const float* p, int l, const float* d_out, float* d_in, int rows) {
    const VaeLayer& layer = layers_[static_cast<size_t>(l)];
    const float one = 1.0f, zero = 0.0f;
    const int o = static_cast<int>(layer.outputs), i = static_cast<int>(layer.inputs);
    CARDIOBO_CUBLAS_CHECK(cublasSgemm(blas_.get(), CUBLAS_OP_T, CUBLAS_OP_N, i, rows, o, &one, p + layer.weight_offset, o,
                                      d_out, o, &zero, d_in, i));
  }

  void gemm_weight_gradient(float* g, int l, const float* in, const float* d_out, int rows) {
    const VaeLayer& layer = layers_[static_cast<size_t>(l)];
    const float one = 1.0f, zero = 0.0f;
    const int o = static_cast<int>(layer.outputs), i = static_cast<int>(layer.inputs);
    CARDIOBO_CUBLAS_CHECK(cublasSgemm(blas_.get(), CUBLAS_OP_N, CUBLAS_OP_T, o, i, rows, &one, d_out, o, in, i, &zero,
                                      g + layer.weight_offset, o));
  }

  // ---- launches ----

  /// y = epilogue(x W_l + b_l).
  void dense(const float* p, int l, const float* in, float* out, int rows, Epilogue epilogue) {
    gemm_forward(p, l, in, out, rows);
    const VaeLayer& layer = layers_[static_cast<size_t>(l)];
    const float* b = p + layer.bias_offset;
    const long long cols = layer.outputs;
    switch (epilogue) {
      case Epilogue::Sigmoid: bias_epilogue<Epilogue::Sigmoid><<<rows, kThreads, 0, stream_.get()>>>(out, b, cols); break;
      case Epilogue::Elu: bias_epilogue<Epilogue::Elu><<<rows, kThreads, 0, stream_.get()>>>(out, b, cols); break;
      case Epilogue::Softplus: bias_epilogue<Epilogue::Softplus><<<rows, kThreads, 0, stream_.get()>>>(out, b, cols); break;
      case Epilogue::Identity: bias_epilogue<Epilogue::Identity><<<rows, kThreads, 0, stream_.get()>>>(out, b, cols); break;
    }
    CARDIOBO_CUDA_CHECK_LAUNCH();
  }

  /// d ← d ⊙ epilogue'(y) and the bias gradient of layer @p l ← Σ_rows d.
  void slope_and_bias_gradient(float* g, int l, float* d, const float* y, int rows, Epilogue epilogue) {
    const VaeLayer& layer = layers_[static_cast<size_t>(l)];
    const long long cols = layer.outputs;
    const dim3 grid(static_cast<unsigned>((cols + kTileColumns - 1) / kTileColumns)), block(kTileColumns, kTileLanes);
    float* b = g + layer.bias_offset;
    switch (epilogue) {
      case Epilogue::Sigmoid: slope_and_column_sums<Epilogue::Sigmoid><<<grid, block, 0, stream_.get()>>>(d, y, rows, cols, b); break;
      case Epilogue::Elu: slope_and_column_sums<Epilogue::Elu><<<grid, block, 0, stream_.get()>>>(d, y, rows, cols, b); break;
      case Epilogue::Softplus: slope_and_column_sums<Epilogue::Softplus><<<grid, block, 0, stream_.get()>>>(d, y, rows, cols, b); break;
      case Epilogue::Identity: slope_and_column_sums<Epilogue::Identity><<<grid, block, 0, stream_.get()>>>(d, y, rows, cols, b); break;
    }
    CARDIOBO_CUDA_CHECK_LAUNCH();
  }

  void gather(int rows, const PassCursor* cursor) {
    const long long n = architecture_.inputs;
    if (masks_.size() > 0) {
      gather_rows<<<rows, kThreads, 0, stream_.get()>>>(masks_.data(), n, cursor, work_.x.data());
    } else {
      gather_rows<<<rows, kThreads, 0, stream_.get()>>>(values_.data(), n, cursor, work_.x.data());
    }
    CARDIOBO_CUDA_CHECK_LAUNCH();
  }

  /// Forward pass and row losses of the cursor's batch at parameters @p p; with @p g, also the
  /// backward pass into @p g (src/cpu/vae_cpu.cpp `pass` and `backward`, step for step).
  void enqueue_loss(const float* p, float* g, int rows, const PassCursor* cursor) {
    Workspace& w = work_;
    const Epilogue act = hidden_epilogue();
    const int d = static_cast<int>(architecture_.latent);
    const long long n = architecture_.inputs;
    gather(rows, cursor);
    dense(p, 0, w.x.data(), w.h1.data(), rows, act);
    dense(p, 1, w.h1.data(), w.h2.data(), rows, act);
    gemm_forward(p, 2, w.h2.data(), w.head.data(), rows);
    reparameterise<<<(rows + kThreads - 1) / kThreads, kThreads, 0, stream_.get()>>>(
        w.head.data(), p + layers_[2].bias_offset, cursor, rows, d, w.epsilon.data(), w.z.data(), w.row_kl.data());
    CARDIOBO_CUDA_CHECK_LAUNCH();
    dense(p, 3, w.z.data(), w.g1.data(), rows, act);
    dense(p, 4, w.g1.data(), w.g2.data(), rows, act);
    gemm_forward(p, 5, w.g2.data(), w.out.data(), rows);
    const float scale = 1.0f / static_cast<float>(rows);
    const float* b5 = p + layers_[5].bias_offset;
    const bool bernoulli = architecture_.likelihood == VaeLikelihood::Bernoulli;
    if (g == nullptr) {
      if (bernoulli) {
        reconstruction<VaeLikelihood::Bernoulli, false><<<rows, kThreads, 0, stream_.get()>>>(
            w.out.data(), b5, w.x.data(), n, scale, nullptr, w.row_reconstruction.data());
      } else {
        reconstruction<VaeLikelihood::Gaussian, false><<<rows, kThreads, 0, stream_.get()>>>(
            w.out.data(), b5, w.x.data(), n, scale, nullptr, w.row_reconstruction.data());
      }
      CARDIOBO_CUDA_CHECK_LAUNCH();
      return;
    }
    if (bernoulli) {
      reconstruction<VaeLikelihood::Bernoulli, true><<<rows, kThreads, 0, stream_.get()>>>(
          w.out.data(), b5, w.x.data(), n, scale, w.d_out.data(), w.row_reconstruction.data());
    } else {
      reconstruction<VaeLikelihood::Gaussian, true><<<rows, kThreads, 0, stream_.get()>>>(
          w.out.data(), b5, w.x.data(), n, scale, w.d_out.data(), w.row_reconstruction.data());
    }
    CARDIOBO_CUDA_CHECK_LAUNCH();
    // Decoder.
    slope_and_bias_gradient(g, 5, w.d_out.data(), nullptr, rows, Epilogue::Identity);
    gemm_weight_gradient(g, 5, w.g2.data(), w.d_out.data(), rows);
    gemm_input_gradient(p, 5, w.d_out.data(), w.d_a.data(), rows);
    slope_and_bias_gradient(g, 4, w.d_a.data(), w.g2.data(), rows, act);
    gemm_weight_gradient(g, 4, w.g1.data(), w.d_a.data(), rows);
    gemm_input_gradient(p, 4, w.d_a.data(), w.d_b.data(), rows);
    slope_and_bias_gradient(g, 3, w.d_b.data(), w.g1.data(), rows, act);
    gemm_weight_gradient(g, 3, w.z.data(), w.d_b.data(), rows);
    gemm_input_gradient(p, 3, w.d_b.data(), w.d_z.data(), rows);
    // Reparameterisation and KL.
    head_gradient<<<(rows * d + kThreads - 1) / kThreads, kThreads, 0, stream_.get()>>>(
        w.head.data(), w.epsilon.data(), w.d_z.data(), rows, d, scale, w.d_head.data());
    CARDIOBO_CUDA_CHECK_LAUNCH();
    // Encoder.
    slope_and_bias_gradient(g, 2, w.d_head.data(), nullptr, rows, Epilogue::Identity);
    gemm_weight_gradient(g, 2, w.h2.data(), w.d_head.data(), rows);
    gemm_input_gradient(p, 2, w.d_head.data(), w.d_a.data(), rows);
    slope_and_bias_gradient(g, 1, w.d_a.data(), w.h2.data(), rows, act);
    gemm_weight_gradient(g, 1, w.h1.data(), w.d_a.data(), rows);
    gemm_input_gradient(p, 1, w.d_a.data(), w.d_b.data(), rows);
    slope_and_bias_gradient(g, 0, w.d_b.data(), w.h1.data(), rows, act);
    gemm_weight_gradient(g, 0, w.x.data(), w.d_b.data(), rows);
  }

  void finish(int rows, PassCursor* cursor) {
    finish_pass<<<1, kThreads, 0, stream_.get()>>>(work_.row_reconstruction.data(), work_.row_kl.data(), rows, cursor);
    CARDIOBO_CUDA_CHECK_LAUNCH();
  }

  /// Forward, backward, Adam and the loss slot of the cursor's batch: one training step.
  void enqueue_training_step(int rows, PassCursor* cursor) {
    enqueue_loss(parameters_.data(), gradient_.data(), rows, cursor);
    const auto count = static_cast<long long>(parameters_.size());
    const int blocks = static_cast<int>(std::min<long long>((count + kThreads - 1) / kThreads, 4096));
    adam_step<<<blocks, kThreads, 0, stream_.get()>>>(parameters_.data(), first_moment_.data(), second_moment_.data(),
                                                      gradient_.data(), count, cursor);
    CARDIOBO_CUDA_CHECK_LAUNCH();
    finish(rows, cursor);
  }

  /// The captured full-batch step on the epoch cursor (captured again only when the batch size or
  /// a buffer it reads has changed).
  const CudaGraphExec& training_graph(int rows) {
    if (graph_rows_ != rows) {
      graph_ = CudaGraphExec();
      CARDIOBO_CUDA_CHECK(cudaStreamBeginCapture(stream_.get(), cudaStreamCaptureModeThreadLocal));
      try {
        enqueue_training_step(rows, train_cursor_.data());
      } catch (...) {
        cudaGraph_t broken = nullptr;
        cudaStreamEndCapture(stream_.get(), &broken);
        if (broken) cudaGraphDestroy(broken);
        throw;
      }
      graph_ = CudaGraphExec::end_capture(stream_.get());
      graph_rows_ = rows;
    }
    return graph_;
  }

  /// μ and log σ² of @p total rows, chunk by chunk; @p load puts a chunk's x into the workspace.
  template <class Load>
  VaeEncoding encode_rows(long total, Load load) {
    const long d = architecture_.latent;
    VaeEncoding encoding;
    encoding.mean.resize(total, d);
    encoding.log_variance.resize(total, d);
    if (total == 0) return encoding;
    reserve_rows(std::min(total, kChunkRows));
    FloatMatrixRM head(total, 2 * d);
    const float* p = parameters_.data();
    for (long first = 0; first < total; first += kChunkRows) {
      const long rows = std::min(kChunkRows, total - first);
      load(first, rows);
      dense(p, 0, work_.x.data(), work_.h1.data(), static_cast<int>(rows), hidden_epilogue());
      dense(p, 1, work_.h1.data(), work_.h2.data(), static_cast<int>(rows), hidden_epilogue());
      dense(p, 2, work_.h2.data(), work_.head.data(), static_cast<int>(rows), Epilogue::Identity);
      download_async(head.data() + first * 2 * d, work_.head.data(), static_cast<std::size_t>(rows * 2 * d), stream_.get());
      // The next chunk's load overwrites the workspace and, for encode_loaded, the cursor (whose
      // upload from the stack must not race a later one).
      synchronise();
    }
    encoding.mean = head.leftCols(d);
    encoding.log_variance = head.rightCols(d);
    return encoding;
  }

  static BatchLoss mean_loss(const double* sums, int rows) {
    BatchLoss loss;
    loss.samples = rows;
    loss.reconstruction = sums[0] / rows;
    loss.kl = sums[1] / rows;
    return loss;
  }

  void check_indices(const std::vector<long>& indices) const {
    if (samples_ == 0) throw InputError("VAE: no data loaded");
    for (long row : indices) {
      if (row < 0 || row >= samples_) {
        throw InputError("VAE: sample index " + std::to_string(row) + " outside the loaded data (0.." +
                         std::to_string(samples_ - 1) + ")");
      }
    }
  }

  void check_rows(long rows) const {
    // Sample indices travel as int32 and the Philox counter takes 32 bits of them.
    if (rows > 0x7fffffffL) throw InputError("VAE data: " + std::to_string(rows) + " samples exceed the GPU engine's 2³¹ − 1");
  }

  DeviceSelection device_;
  VaeArchitecture architecture_;
  AdamOptions adam_;
  std::vector<VaeLayer> layers_;
  std::string name_;
  CudaStream stream_;
  DeviceBuffer<unsigned char> blas_workspace_;
  CublasHandle blas_;  // declared after its workspace: destroyed first
  DeviceBuffer<float> parameters_, gradient_, first_moment_, second_moment_, point_;
  long step_ = 0;
  DeviceBuffer<std::uint8_t> masks_;
  DeviceBuffer<float> values_;
  long samples_ = 0;
  Workspace work_;
  long rows_ = 0;  ///< workspace height
  DeviceBuffer<PassCursor> train_cursor_, aux_cursor_;
  DeviceBuffer<int> epoch_order_, aux_order_;
  DeviceBuffer<vae_math::AdamCoefficients> epoch_adam_, aux_adam_;
  DeviceBuffer<double> epoch_losses_, aux_losses_;
  CudaGraphExec graph_;  // declared last: destroyed before the buffers it reads
  int graph_rows_ = 0;   ///< batch size of graph_ (0: none)
};

}  // namespace

std::unique_ptr<VaeEngine> make_vae_engine(const VaeArchitecture& architecture, Precision precision,
                                           const AdamOptions& adam, int ordinal) {
  architecture.validate();
  if (precision != Precision::Float32) {
    throw DeviceError("--device cuda: the VAE's GPU engine computes in float32 only; use --device cpu for float64");
  }
  return std::make_unique<CudaVaeEngine>(architecture, adam, ordinal);
}

}  // namespace cardiobo::cuda
