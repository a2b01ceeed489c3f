#pragma once
// The CUDA VAE engine's fused element-wise kernels (vae_cuda.cu): the formulas of vae_math.hpp
// between the cuBLAS GEMMs, each sum in a fixed order (no atomics) so that results are
// bit-reproducible on a given GPU, which exact resumption needs. Included by vae_cuda.cu only.

#include <cstdint>

#include "cardiobo/learning/vae.hpp"
#include "cardiobo/learning/vae_math.hpp"
#include "cuda/cuda_check.hpp"

namespace cardiobo::cuda::vae_detail {

/// Rows per pass of evaluate/encode/decode, as on the CPU; also the workspace's smallest height,
/// so that a training batch up to this size never reallocates it (which would void the graph).
constexpr long kChunkRows = 1024;
constexpr int kThreads = 256;
/// Column tile × row lanes of the column-sum kernels (bias gradients).
constexpr int kTileColumns = 32, kTileLanes = 32;
/// cuBLAS inside a captured graph must not allocate: it gets its own workspace.
constexpr std::size_t kBlasWorkspaceBytes = 32u << 20;

/// Where the kernels of one pass find their rows, noise, Adam constants and loss slot; it lives
/// in device memory so that a captured graph reads the current batch from it.
struct PassCursor {
  const int* order;              ///< sample indices; batch k is order[k·stride ...]
  long long stride;              ///< rows between consecutive batches
  unsigned long long seed;       ///< noise of batch k: stream first_stream + k·stream_per_batch
  unsigned long long first_stream;
  unsigned long long stream_per_batch;
  const vae_math::AdamCoefficients* adam;  ///< one per batch (training only)
  double* losses;                ///< two per batch: Σ reconstruction, Σ KL over its rows
  long long batch;               ///< the batch in progress; finish_pass advances it
};

__device__ inline const int* batch_rows(const PassCursor* cursor) {
  return cursor->order + cursor->batch * cursor->stride;
}

/// Which epilogue a bias kernel applies: a hidden activation or none.
enum class Epilogue { Sigmoid, Elu, Softplus, Identity };

template <Epilogue E>
__device__ inline float apply(float a) {
  if constexpr (E == Epilogue::Sigmoid) return vae_math::activate(VaeActivation::Sigmoid, a);
  if constexpr (E == Epilogue::Elu) return vae_math::activate(VaeActivation::Elu, a);
  if constexpr (E == Epilogue::Softplus) return vae_math::activate(VaeActivation::Softplus, a);
  return a;
}

template <Epilogue E>
__device__ inline float slope(float y) {
  if constexpr (E == Epilogue::Sigmoid) return vae_math::activation_slope(VaeActivation::Sigmoid, y);
  if constexpr (E == Epilogue::Elu) return vae_math::activation_slope(VaeActivation::Elu, y);
  if constexpr (E == Epilogue::Softplus) return vae_math::activation_slope(VaeActivation::Softplus, y);
  return 1.0f;
}

Epilogue epilogue_of(VaeActivation activation) {
  switch (activation) {
    case VaeActivation::Sigmoid: return Epilogue::Sigmoid;
    case VaeActivation::Elu: return Epilogue::Elu;
    case VaeActivation::Softplus: return Epilogue::Softplus;
  }
  return Epilogue::Identity;
}

/// Sum of one double per thread over a block of kThreads, in a fixed tree order; the result is
/// valid in thread 0.
__device__ inline double block_sum(double value, double* shared) {
  shared[threadIdx.x] = value;
  __syncthreads();
  for (int half = kThreads / 2; half > 0; half /= 2) {
    if (static_cast<int>(threadIdx.x) < half) shared[threadIdx.x] += shared[threadIdx.x + half];
    __syncthreads();
  }
  return shared[0];
}

// ---- kernels --------------------------------------------------------------------------------------

/// x ← the batch's rows of the loaded data as float (one block per row: coalesced along nodes).
template <class Source>
__global__ void gather_rows(const Source* data, long long n, const PassCursor* cursor, float* x) {
  const long long sample = batch_rows(cursor)[blockIdx.x];
  const Source* src = data + sample * n;
  float* dst = x + static_cast<long long>(blockIdx.x) * n;
  for (long long k = threadIdx.x; k < n; k += blockDim.x) dst[k] = static_cast<float>(src[k]);
}

/// y ← epilogue(y + b) row by row (one block per row).
template <Epilogue E>
__global__ void bias_epilogue(float* y, const float* bias, long long cols) {
  float* row = y + static_cast<long long>(blockIdx.x) * cols;
  for (long long k = threadIdx.x; k < cols; k += blockDim.x) row[k] = apply<E>(row[k] + bias[k]);
}

/// The reparameterisation z = μ + σ ε (Kingma & Welling 2014, §2.4) and each row's KL, one thread
/// per row: head ← head + b (kept for the backward pass), ε of (sample, component) from the
/// counter generator exactly as the CPU draws it.
__global__ void reparameterise(float* head, const float* bias, const PassCursor* cursor, int rows, int d,
                               float* epsilon, float* z, double* row_kl) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= rows) return;
  const auto sample = static_cast<std::uint32_t>(batch_rows(cursor)[i]);
  const unsigned long long stream = cursor->first_stream + cursor->batch * cursor->stream_per_batch;
  double kl = 0.0;
  for (int j = 0; j < d; ++j) {
    const float mean = head[i * 2 * d + j] + bias[j];
    const float log_variance = head[i * 2 * d + d + j] + bias[d + j];
    head[i * 2 * d + j] = mean;
    head[i * 2 * d + d + j] = log_variance;
    const float eps = static_cast<float>(counter_normal(cursor->seed, stream, sample, static_cast<std::uint32_t>(j)));
    epsilon[i * d + j] = eps;
    z[i * d + j] = mean + vae_math::exp_of(0.5f * log_variance) * eps;
    kl += vae_math::kl_term(mean, log_variance);
  }
  row_kl[i] = kl;
}

/// Each row's −log p(x | z) from the output layer's pre-bias values (one block per row), and with
/// Slopes its derivative × 1/B into d_out, the start of the backward pass.
template <VaeLikelihood L, bool Slopes>
__global__ void reconstruction(const float* out, const float* bias, const float* x, long long n, float scale,
                               float* d_out, double* row_reconstruction) {
  __shared__ double shared[kThreads];
  const long long offset = static_cast<long long>(blockIdx.x) * n;
  double sum = 0.0;
  for (long long k = threadIdx.x; k < n; k += blockDim.x) {
    const float value = out[offset + k] + bias[k], target = x[offset + k];
    if constexpr (L == VaeLikelihood::Bernoulli) {
      float s;
      sum += vae_math::bernoulli_nll_with_slope(value, target, s);
      if constexpr (Slopes) d_out[offset + k] = scale * s;
    } else {
      sum += vae_math::gaussian_nll(value, target);
      if constexpr (Slopes) d_out[offset + k] = scale * (value - target);
    }
  }
  const double total = block_sum(sum, shared);
  if (threadIdx.x == 0) row_reconstruction[blockIdx.x] = total;
}

/// d ← d ⊙ act'(y) (when y is given) and bias_gradient ← Σ_rows d. A block owns kTileColumns
/// columns; kTileLanes lanes each sum every kTileLanes-th row in order, then lane 0 adds the lanes
/// in order: a fixed order for any launch, and coalesced along the columns.
template <Epilogue E>
__global__ void slope_and_column_sums(float* d, const float* y, int rows, long long cols, float* bias_gradient) {
  __shared__ float partial[kTileLanes][kTileColumns + 1];
  const long long col = static_cast<long long>(blockIdx.x) * kTileColumns + threadIdx.x;
  float sum = 0.0f;
  if (col < cols) {
    for (int r = threadIdx.y; r < rows; r += kTileLanes) {
      const long long k = r * cols + col;
      float value = d[k];
      if constexpr (E != Epilogue::Identity) {
        value *= slope<E>(y[k]);
        d[k] = value;
      }
      sum += value;
    }
  }
  partial[threadIdx.y][threadIdx.x] = sum;
  __syncthreads();
  if (threadIdx.y == 0 && col < cols) {
    float total = partial[0][threadIdx.x];
    for (int lane = 1; lane < kTileLanes; ++lane) total += partial[lane][threadIdx.x];
    bias_gradient[col] = total;
  }
}

/// The latent head's gradient (one thread per row and component), as src/cpu/vae_cpu.cpp
/// `backward`: z = μ + e^{½ log σ²} ε gives ∂z/∂μ = 1, ∂z/∂log σ² = ½ σ ε; KL adds μ/B and
/// ½(σ² − 1)/B.
__global__ void head_gradient(const float* head, const float* epsilon, const float* d_z, int rows, int d, float scale,
                              float* d_head) {
  const int t = blockIdx.x * blockDim.x + threadIdx.x;
  if (t >= rows * d) return;
  const int i = t / d, j = t % d;
  const float mean = head[i * 2 * d + j], log_variance = head[i * 2 * d + d + j];
  const float sigma = vae_math::exp_of(0.5f * log_variance);
  const float dz = d_z[i * d + j];
  d_head[i * 2 * d + j] = dz + scale * mean;
  d_head[i * 2 * d + d + j] = vae_math::mul_add(dz * 0.5f * sigma, epsilon[i * d + j], scale * 0.5f * (sigma * sigma - 1.0f));
}

/// One Adam step over the flat vector with the constants of the cursor's batch.
__global__ void adam_step(float* p, float* m, float* v, const float* g, long long count, const PassCursor* cursor) {
  const vae_math::AdamCoefficients c = cursor->adam[cursor->batch];
  for (long long k = blockIdx.x * static_cast<long long>(blockDim.x) + threadIdx.x; k < count;
       k += static_cast<long long>(gridDim.x) * blockDim.x) {
    float pk = p[k], mk = m[k], vk = v[k];
    vae_math::adam_update(pk, mk, vk, g[k], c);
    p[k] = pk, m[k] = mk, v[k] = vk;
  }
}

/// The batch's loss sums into its slot (fixed-order block sum), then the cursor moves on.
__global__ void finish_pass(const double* row_reconstruction, const double* row_kl, int rows, PassCursor* cursor) {
  __shared__ double shared[kThreads];
  double reconstruction = 0.0, kl = 0.0;
  for (int i = threadIdx.x; i < rows; i += kThreads) reconstruction += row_reconstruction[i], kl += row_kl[i];
  const double total_reconstruction = block_sum(reconstruction, shared);
  __syncthreads();
  const double total_kl = block_sum(kl, shared);
  if (threadIdx.x == 0) {
    cursor->losses[2 * cursor->batch] = total_reconstruction;
    cursor->losses[2 * cursor->batch + 1] = total_kl;
    ++cursor->batch;
  }
}

}  // namespace cardiobo::cuda::vae_detail
