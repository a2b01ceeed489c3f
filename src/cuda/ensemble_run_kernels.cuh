#pragma once
// The small kernels of the CUDA simulator's run loop (ensemble_run_kernels.cu): the ECG record,
// the step counter, the state's fill and its permutation between the problem's node order and
// slice order, and the search for a blow-up. The grid-stride kernels take their grid of
// @p blocks blocks of 256 threads from the caller, which sizes one grid for all of them.

#include <cuda_runtime.h>

#include <cstdint>

namespace cardiobo::cuda::detail {

/// find_non_finite's "nothing found" (what a memset of 0xff bytes writes).
constexpr unsigned long long kNoFailure = ~0ULL;

/// Writes the ECG sample at step *@p step_counter + @p local_step from @p scratch (Yᵀ, B × L
/// column-major) into the record @p ecg (B × T × L).
void launch_store_sample(const float* scratch, float* ecg, int fields, int leads, long samples, const long* step_counter,
                         int local_step, int steps_per_sample, cudaStream_t stream);

/// Adds @p steps to the device's step counter (a graph's last node).
void launch_advance_counter(long* step_counter, int steps, cudaStream_t stream);

/// Sets @p count values to @p value.
void launch_fill_values(float* values, long count, float value, int blocks, cudaStream_t stream);

/// sliced (N × B' in slice order) from original (N × B in the problem's order).
void launch_to_slice_order(const float* original, float* sliced, const std::int32_t* original_node, long nodes, int fields,
                           int padded_fields, int blocks, cudaStream_t stream);

/// original (N × B in the problem's order) from sliced (N × B' in slice order).
void launch_to_problem_order(const float* sliced, float* original, const std::int32_t* original_node, long nodes, int fields,
                             int padded_fields, int blocks, cudaStream_t stream);

/// The earliest non-finite ECG value and final-state node-field into @p first[0] and
/// @p first[1], which the caller has set to kNoFailure.
void launch_find_non_finite(const float* ecg, long ecg_values, int leads, long samples, const float* u, long nodes,
                            int padded_fields, int fields, const std::int32_t* original_node, unsigned long long* first,
                            int blocks, cudaStream_t stream);

}  // namespace cardiobo::cuda::detail
