#pragma once
// The L1-gather step kernel (gathered_euler_step, step_gather.cu): the per-step kernel without
// the halo staging, for halos too wide to stage.

#include <cuda_runtime.h>

#include "cuda/ensemble_views.cuh"

namespace cardiobo::cuda::detail {

/// One step of the L1-gather kernel with @p fields fields per block (1, 2, 4, 8, 16 or 32) on
/// @p stream.
void launch_gathered_step(int fields, const OperatorView& op, const StateView& s, const Clock& clock, const ModelConstants& m,
                          cudaStream_t stream);

}  // namespace cardiobo::cuda::detail
