// The small kernels of the CUDA simulator's run loop (ensemble_run_kernels.cuh has the launch
// side).

#include <algorithm>

#include "cuda/cuda_check.hpp"
#include "cuda/ensemble_run_kernels.cuh"

namespace cardiobo::cuda::detail {

namespace {

/// Writes the ECG of the sample just computed (scratch: Yᵀ, B × L column-major, lead l of field b
/// at l·B + b) into the record in the result's layout B × T × L (field b, sample s, lead l at
/// (b·T + s)·L + l), so that the record comes back to the host as it is; transposed on the host
/// instead, each value would be a scattered write there.
__global__ void store_sample(const float* scratch, float* ecg, int fields, int leads, long samples, const long* step_counter,
                             int local_step, int steps_per_sample) {
  const long sample = (*step_counter + local_step) / steps_per_sample;
  const long values = static_cast<long>(fields) * leads;
  for (long k = blockIdx.x * static_cast<long>(blockDim.x) + threadIdx.x; k < values; k += gridDim.x * static_cast<long>(blockDim.x)) {
    const long b = k / leads, l = k - b * leads;
    ecg[(b * samples + sample) * leads + l] = scratch[l * fields + b];
  }
}

__global__ void advance_counter(long* step_counter, int steps) { *step_counter += steps; }

__global__ void fill_values(float* values, long count, float value) {
  for (long k = blockIdx.x * static_cast<long>(blockDim.x) + threadIdx.x; k < count; k += gridDim.x * static_cast<long>(blockDim.x)) {
    values[k] = value;
  }
}

// The problem's node order and the simulator's slice order meet on the device: permuted on the
// host, every node-field would be a scattered access there (docs/performance.md has its cost),
// where the device does it at its own bandwidth and the host only copies contiguous arrays.

/// sliced (N × B' in slice order) from original (N × B in the problem's order); padding fields
/// repeat the last real one.
__global__ void to_slice_order(const float* original, float* sliced, const std::int32_t* original_node, long nodes,
                               int fields, int padded_fields) {
  for (long k = blockIdx.x * static_cast<long>(blockDim.x) + threadIdx.x; k < nodes * padded_fields;
       k += gridDim.x * static_cast<long>(blockDim.x)) {
    const long row = k / padded_fields, b = k - row * padded_fields;
    sliced[k] = original[static_cast<long>(original_node[row]) * fields + min(b, static_cast<long>(fields - 1))];
  }
}

/// original (N × B in the problem's order) from sliced (N × B' in slice order), without the
/// padding fields.
__global__ void to_problem_order(const float* sliced, float* original, const std::int32_t* original_node, long nodes,
                                 int fields, int padded_fields) {
  for (long k = blockIdx.x * static_cast<long>(blockDim.x) + threadIdx.x; k < nodes * fields;
       k += gridDim.x * static_cast<long>(blockDim.x)) {
    const long row = k / fields, b = k - row * fields;
    original[static_cast<long>(original_node[row]) * fields + b] = sliced[row * padded_fields + b];
  }
}

/// A run's earliest failure, as the least key of a non-finite value (atomicMin; kNoFailure when
/// none): first[0] over the ECG record (B × T × L), key sample · B + field; first[1] over the
/// final state u (N × B' in slice order, real fields only), key original node · B + field.
__global__ void find_non_finite(const float* ecg, long ecg_values, int leads, long samples, const float* u, long nodes,
                                int padded_fields, int fields, const std::int32_t* original_node, unsigned long long* first) {
  const long stride = gridDim.x * static_cast<long>(blockDim.x);
  const long start = blockIdx.x * static_cast<long>(blockDim.x) + threadIdx.x;
  for (long k = start; k < ecg_values; k += stride) {
    if (isfinite(ecg[k])) continue;
    const long b = k / (leads * samples), sample = k / leads % samples;
    atomicMin(&first[0], static_cast<unsigned long long>(sample * fields + b));
  }
  for (long k = start; k < nodes * padded_fields; k += stride) {
    const long row = k / padded_fields, b = k - row * padded_fields;
    if (b >= fields || isfinite(u[k])) continue;
    atomicMin(&first[1], static_cast<unsigned long long>(original_node[row]) * fields + b);
  }
}

}  // namespace

void launch_store_sample(const float* scratch, float* ecg, int fields, int leads, long samples, const long* step_counter,
                         int local_step, int steps_per_sample, cudaStream_t stream) {
  const long values = static_cast<long>(fields) * leads;
  store_sample<<<std::max(1L, std::min(64L, (values + 255) / 256)), 256, 0, stream>>>(scratch, ecg, fields, leads, samples,
                                                                                     step_counter, local_step, steps_per_sample);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

void launch_advance_counter(long* step_counter, int steps, cudaStream_t stream) {
  advance_counter<<<1, 1, 0, stream>>>(step_counter, steps);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

void launch_fill_values(float* values, long count, float value, int blocks, cudaStream_t stream) {
  fill_values<<<blocks, 256, 0, stream>>>(values, count, value);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

void launch_to_slice_order(const float* original, float* sliced, const std::int32_t* original_node, long nodes, int fields,
                           int padded_fields, int blocks, cudaStream_t stream) {
  to_slice_order<<<blocks, 256, 0, stream>>>(original, sliced, original_node, nodes, fields, padded_fields);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

void launch_to_problem_order(const float* sliced, float* original, const std::int32_t* original_node, long nodes, int fields,
                             int padded_fields, int blocks, cudaStream_t stream) {
  to_problem_order<<<blocks, 256, 0, stream>>>(sliced, original, original_node, nodes, fields, padded_fields);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

void launch_find_non_finite(const float* ecg, long ecg_values, int leads, long samples, const float* u, long nodes,
                            int padded_fields, int fields, const std::int32_t* original_node, unsigned long long* first,
                            int blocks, cudaStream_t stream) {
  find_non_finite<<<blocks, 256, 0, stream>>>(ecg, ecg_values, leads, samples, u, nodes, padded_fields, fields, original_node,
                                              first);
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

}  // namespace cardiobo::cuda::detail
