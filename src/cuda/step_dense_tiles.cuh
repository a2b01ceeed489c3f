#pragma once
// The dense-tile step kernel (dense_tile_euler_step, step_dense_tiles.cu): each slice's operator
// as a dense tile on the tensor cores (3×TF32), reached only through StepPath::DenseTiles.

#include <cuda_runtime.h>

#include "cuda/ensemble_views.cuh"

namespace cardiobo::cuda::detail {

/// Shared memory of a dense-tile block of @p fields fields for slices of up to @p max_steps
/// k-steps of 8 halo columns.
long dense_tile_shared_bytes(int fields, long max_steps);

/// Lets the dense-tile kernel of @p fields fields per block (16, 32 or 64) use @p bytes of dynamic
/// shared memory; outside any graph capture.
void allow_dense_tile_shared_memory(int fields, long bytes);

/// One step of the dense-tile kernel with @p fields fields per block on @p stream.
void launch_dense_step(int fields, const OperatorView& op, const DenseTileView& tiles, const StateView& s,
                       const Clock& clock, const ModelConstants& m, long max_steps, cudaStream_t stream);

}  // namespace cardiobo::cuda::detail
