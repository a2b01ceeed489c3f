// The per-step kernel: one time step (node_step) of F fields of one slice per block, its halo staged
// in shared memory (step_per_step.cuh has the launch side).

#include "cuda/cuda_check.hpp"
#include "cuda/step_common.cuh"
#include "cuda/step_per_step.cuh"

namespace cardiobo::cuda::detail {

namespace {

/// One forward-Euler step of F = P·T fields of one slice: block = 32 rows × S × T threads, thread
/// (row, split, lane) holding fields [lane·P, lane·P + P) and summing every S-th group of the
/// row's non-zeros. Splitting the row shortens each thread's chain of operator loads S-fold and
/// multiplies the warps that hide them (the step is latency-bound where the problem fills a
/// fraction of the card's thread slots: docs/performance.md). The T lanes of a (row, split) are
/// adjacent, so that the eight threads of a quarter-warp read one halo node's 32 consecutive
/// floats. With the splits adjacent instead, a quarter-warp reads two nodes' fields on the same
/// banks, which (by our reading) doubles the product's shared-memory wavefronts; that layout ran
/// slower from B = 32 on.
template <int P, int T, int S, bool Streamed>
__global__ void __launch_bounds__(kSliceRows * T * S)
    sliced_euler_step(OperatorView op, StateView s, Clock clock, ModelConstants m) {
  extern __shared__ float halo_state[];  // halo × F
  constexpr int F = P * T;
  const long step = *clock.step_counter + clock.local_step;
  const float* __restrict__ u = (step & 1) ? s.u_odd : s.u_even;
  float* __restrict__ u_next = (step & 1) ? s.u_even : s.u_odd;
  const int slice = blockIdx.x;
  const int field0 = blockIdx.y * F;
  const int halo0 = op.halo_start[slice];
  const int halo = op.halo_start[slice + 1] - halo0;
  stage_halo<P, T>(u, s.padded_fields, field0, op.halo_nodes + halo0, halo, halo, F, halo_state);

  static_assert(T * S <= 32, "the threads of a row share a warp");
  const int lane = threadIdx.x % T, split = threadIdx.x / T % S, r = threadIdx.x / (T * S);
  const int row = slice * kSliceRows + r;
  const bool active = row < op.nodes;
  // Four consecutive non-zeros of the row per iteration: one 16-byte load of values, one 8-byte
  // load of halo indices (sliced_operator.hpp), and each row stops at its own length.
  const long first = op.entry_start[slice];
  const int groups = active ? op.row_nonzeros[row] / 4 : 0;
  const float4* __restrict__ values = reinterpret_cast<const float4*>(op.values + first) + r;
  const uint2* __restrict__ columns = reinterpret_cast<const uint2*>(op.local_columns + first) + r;
  float diffusion[P] = {};
  sell_row_product<P, F, S, Streamed>(values, columns, kSliceRows, split, groups, halo_state, lane * P, diffusion);
  // Rows past the heart stay until here: every lane of a warp takes part in the shuffles.
#pragma unroll
  for (int width = S / 2; width > 0; width /= 2) {
#pragma unroll
    for (int p = 0; p < P; ++p) diffusion[p] += __shfl_xor_sync(0xffffffffu, diffusion[p], width * T);
  }
  if (!active || split != 0) return;

  update_node_fields<P>(s, u, u_next, static_cast<long>(row) * s.padded_fields + field0 + lane * P, row, step, clock.dt, m,
                        diffusion);
}

}  // namespace

void launch_step(const StepShape& shape, const OperatorView& op, const StateView& s, const Clock& clock,
                 const ModelConstants& m, long max_halo, cudaStream_t stream) {
  const long halo_bytes = max_halo * shape.fields * static_cast<long>(sizeof(float));
  with_step_kernel(shape, [&](auto p, auto t, auto split, auto streamed) {
    const dim3 grid(static_cast<unsigned>((op.nodes + kSliceRows - 1) / kSliceRows),
                    static_cast<unsigned>(s.padded_fields / shape.fields));
    sliced_euler_step<p(), t(), split(), streamed()><<<grid, kSliceRows * t() * split(), halo_bytes, stream>>>(op, s, clock, m);
    CARDIOBO_CUDA_CHECK_LAUNCH();
  });
}

void allow_large_halos() {
  for (int fields : {1, 2, 4, 8, 16, 32}) {
    for (int split : kRowSplits) {
      if (lanes_per_row(fields) * split > 32) continue;
      for (bool streamed : {false, true}) {
        with_step_kernel(StepShape{fields, split, streamed}, [](auto p, auto t, auto sp, auto st) {
          CARDIOBO_CUDA_CHECK(cudaFuncSetAttribute(sliced_euler_step<p(), t(), sp(), st()>,
                                                   cudaFuncAttributeMaxDynamicSharedMemorySize, static_cast<int>(kMaxHaloBytes)));
        });
      }
    }
  }
}

StepOccupancy step_occupancy(const StepShape& shape, long halo_bytes) {
  StepOccupancy occupancy;
  with_step_kernel(shape, [&](auto p, auto t, auto sp, auto st) {
    occupancy.block_warps = t() * sp() * kSliceRows / 32;
    CARDIOBO_CUDA_CHECK(cudaOccupancyMaxActiveBlocksPerMultiprocessor(&occupancy.blocks_per_multiprocessor,
                                                                      sliced_euler_step<p(), t(), sp(), st()>, kSliceRows * t() * sp(),
                                                                      static_cast<size_t>(halo_bytes)));
  });
  return occupancy;
}

}  // namespace cardiobo::cuda::detail
