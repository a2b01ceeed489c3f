// The L1-gather step kernel: the halo's state read where it lies instead of staged
// (step_gather.cuh has the launch side).

#include "cuda/cuda_check.hpp"
#include "cuda/step_common.cuh"
#include "cuda/step_gather.cuh"
#include "cuda/step_per_step.cuh"

namespace cardiobo::cuda::detail {

namespace {

/// One time step as sliced_euler_step with S = 1, but the halo's state read where it
/// lies, through L1, instead of staged in shared memory. Without shared memory the blocks an SM
/// runs are bounded by registers alone, and L1 (≈ 200 KB free of staging) holds a slice's halo:
/// the remedy for halos too wide to stage many blocks (250 k nodes × 16 fields: up to 1 572
/// nodes, 100 KB a block, two blocks of 4 warps per SM; docs/performance.md). Each non-zero costs
/// one more L1 load, its halo node's index.
template <int P, int T>
__global__ void __launch_bounds__(kSliceRows * T)
    gathered_euler_step(OperatorView op, StateView s, Clock clock, ModelConstants m) {
  const long step = *clock.step_counter + clock.local_step;
  const float* __restrict__ u = (step & 1) ? s.u_odd : s.u_even;
  float* __restrict__ u_next = (step & 1) ? s.u_even : s.u_odd;
  const int slice = blockIdx.x;
  const int field0 = blockIdx.y * P * T;
  const std::int32_t* __restrict__ halo_nodes = op.halo_nodes + op.halo_start[slice];
  const int r = threadIdx.x / T, lane = threadIdx.x - r * T;
  const int row = slice * kSliceRows + r;
  if (row >= op.nodes) return;
  const long first = op.entry_start[slice];
  const int groups = op.row_nonzeros[row] / 4;
  const float4* __restrict__ values = reinterpret_cast<const float4*>(op.values + first) + r;
  const uint2* __restrict__ columns = reinterpret_cast<const uint2*>(op.local_columns + first) + r;
  const float* __restrict__ fields = u + field0 + lane * P;
  float diffusion[P] = {};
  sell_row_product_with<P, 1, false>(
      values, columns, kSliceRows, 0, groups,
      [&](unsigned column, float (&x)[P]) {
        load_fields<P>(fields + static_cast<long>(halo_nodes[column]) * s.padded_fields, x);
      },
      diffusion);
  update_node_fields<P>(s, u, u_next, static_cast<long>(row) * s.padded_fields + field0 + lane * P, row, step, clock.dt, m,
                        diffusion);
}

}  // namespace

void launch_gathered_step(int fields, const OperatorView& op, const StateView& s, const Clock& clock, const ModelConstants& m,
                          cudaStream_t stream) {
  // The per-step kernel's mapping of F to (P, T); S and Streamed do not apply here.
  with_step_kernel(StepShape{fields, 1}, [&](auto p, auto t, auto, auto) {
    const dim3 grid(static_cast<unsigned>((op.nodes + kSliceRows - 1) / kSliceRows), static_cast<unsigned>(s.padded_fields / fields));
    gathered_euler_step<p(), t()><<<grid, kSliceRows * t(), 0, stream>>>(op, s, clock, m);
    CARDIOBO_CUDA_CHECK_LAUNCH();
  });
}

}  // namespace cardiobo::cuda::detail
