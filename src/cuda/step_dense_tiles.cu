// The dense-tile step kernel: a slice's operator as a dense 32 × K tile over its halo, multiplied
// on the tensor cores (step_dense_tiles.cuh has the launch side; cardiobo/sliced_operator.hpp,
// DenseSliceTiles, the tile's layout).

#include <algorithm>
#include <string>
#include <type_traits>

#include "cardiobo/support/error.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/step_common.cuh"
#include "cuda/step_dense_tiles.cuh"

namespace cardiobo::cuda::detail {

namespace {

/// x = hi + lo with hi and lo TF32 (10-bit mantissa) values: hi·hi + hi·lo + lo·hi on the tensor
/// cores carries x·y to about 2⁻²² relative, float32-like ("3×TF32"; Ootomo & Yokota, IJHPCA 2022).
__device__ __forceinline__ void split_tf32(float x, unsigned& hi, unsigned& lo) {
  asm("cvt.rna.tf32.f32 %0, %1;" : "=r"(hi) : "f"(x));
  asm("cvt.rna.tf32.f32 %0, %1;" : "=r"(lo) : "f"(x - __uint_as_float(hi)));
}

/// d += a·b for one 16 × 8 × 8 TF32 tile (PTX mma.m16n8k8, fragments as in DenseSliceTiles).
__device__ __forceinline__ void mma_tf32(float (&d)[4], const unsigned (&a)[4], unsigned b0, unsigned b1) {
  asm("mma.sync.aligned.m16n8k8.row.col.f32.tf32.tf32.f32 {%0, %1, %2, %3}, {%4, %5, %6, %7}, {%8, %9}, {%0, %1, %2, %3};"
      : "+f"(d[0]), "+f"(d[1]), "+f"(d[2]), "+f"(d[3])
      : "r"(a[0]), "r"(a[1]), "r"(a[2]), "r"(a[3]), "r"(b0), "r"(b1));
}

/// One time step (node_step) of F = 8·NT·NG fields of one slice with the operator as a dense tile
/// on the tensor cores (cardiobo/sliced_operator.hpp, DenseSliceTiles): the block stages the
/// halo's state (K × F, zero beyond the halo) in shared memory; warp w multiplies m-tile w % 2 of
/// the 32 × K tile by NT n-tiles of 8 fields in k-steps of 8, with 3×TF32 products; then each
/// thread applies the reaction to the 4·NT node-fields its accumulators hold (rows g, g + 8,
/// fields 2c, 2c + 1 of each n-tile). Where the per-step kernel loads a halo value once per
/// non-zero and field, a fragment here serves 16 rows, so shared-memory traffic per step falls
/// by the tile's density × 16 (about 7× at 1.2 k nodes). kDenseSplit groups of warps take every
/// kDenseSplit-th k-step each and add their partial products through shared memory at the end:
/// with one group the 1.2 k-node halo (≤ 448 × 72 floats at F = 64) let one block of 8 warps run
/// per SM, too few to hide the tile loads (measured, docs/performance.md).
constexpr int kDenseSplit = 4;

template <int NT, int NG>
__global__ void __launch_bounds__(64 * NG * kDenseSplit)
    dense_tile_euler_step(OperatorView op, DenseTileView tiles, StateView s, Clock clock, ModelConstants m) {
  extern __shared__ float halo_state[];  // K × (F + 8): the pad puts a fragment's four rows on distinct banks
  constexpr int F = 8 * NT * NG, kStride = F + 8, kChunks = F / 4;
  const long step = *clock.step_counter + clock.local_step;
  const float* __restrict__ u = (step & 1) ? s.u_odd : s.u_even;
  float* __restrict__ u_next = (step & 1) ? s.u_even : s.u_odd;
  const int slice = blockIdx.x;
  const int field0 = blockIdx.y * F;
  const int halo0 = op.halo_start[slice];
  const int halo = op.halo_start[slice + 1] - halo0;
  const int steps = tiles.steps[slice];
  stage_halo<4, kChunks>(u, s.padded_fields, field0, op.halo_nodes + halo0, halo, steps * 8, kStride, halo_state);

  const int warp = threadIdx.x / 32, lane = threadIdx.x % 32;
  constexpr int kWarpsPerPart = 2 * NG;
  const int m_tile = warp % 2, group = warp / 2 % NG, part = warp / kWarpsPerPart, g = lane / 4, c = lane % 4;
  // Products of the high parts and the two cross terms in separate accumulators: two independent
  // chains of tensor-core instructions per n-tile instead of one of three.
  float main_sum[NT][4] = {}, correction[NT][4] = {};
  const float4* __restrict__ a_tile = reinterpret_cast<const float4*>(tiles.values + tiles.tile_start[slice]) + m_tile * 32 + lane;
  const float* b_base = halo_state + c * kStride + group * NT * 8 + g;
#pragma unroll 2
  for (int j = part; j < steps; j += kDenseSplit) {
    const float4 a = a_tile[j * 64];
    unsigned a_hi[4], a_lo[4];
    split_tf32(a.x, a_hi[0], a_lo[0]);
    split_tf32(a.y, a_hi[1], a_lo[1]);
    split_tf32(a.z, a_hi[2], a_lo[2]);
    split_tf32(a.w, a_hi[3], a_lo[3]);
    const float* b = b_base + j * 8 * kStride;
#pragma unroll
    for (int t = 0; t < NT; ++t) {
      unsigned b_hi[2], b_lo[2];
      split_tf32(b[t * 8], b_hi[0], b_lo[0]);
      split_tf32(b[t * 8 + 4 * kStride], b_hi[1], b_lo[1]);
      mma_tf32(main_sum[t], a_hi, b_hi[0], b_hi[1]);
      mma_tf32(correction[t], a_lo, b_hi[0], b_hi[1]);
      mma_tf32(correction[t], a_hi, b_lo[0], b_lo[1]);
    }
  }
  // Parts 1… hand their sums to part 0 in the staging buffer, which nobody reads any more.
  __syncthreads();
  float* const partial = halo_state + (warp % kWarpsPerPart) * (NT * 4 * 32) + lane;
  constexpr int kPartStride = kWarpsPerPart * NT * 4 * 32;
  if (part > 0) {
#pragma unroll
    for (int t = 0; t < NT; ++t) {
#pragma unroll
      for (int i = 0; i < 4; ++i) partial[(part - 1) * kPartStride + (t * 4 + i) * 32] = main_sum[t][i] + correction[t][i];
    }
  }
  __syncthreads();
  if (part > 0) return;
  float total[NT][4];
#pragma unroll
  for (int t = 0; t < NT; ++t) {
#pragma unroll
    for (int i = 0; i < 4; ++i) {
      total[t][i] = main_sum[t][i] + correction[t][i];
#pragma unroll
      for (int q = 0; q < kDenseSplit - 1; ++q) total[t][i] += partial[q * kPartStride + (t * 4 + i) * 32];
    }
  }

#pragma unroll
  for (int half = 0; half < 2; ++half) {
    const int row = slice * kSliceRows + m_tile * 16 + g + 8 * half;
    if (row >= op.nodes) continue;
#pragma unroll
    for (int t = 0; t < NT; ++t) {
      const float diffusion[2] = {total[t][2 * half], total[t][2 * half + 1]};
      update_node_fields<2>(s, u, u_next, static_cast<long>(row) * s.padded_fields + field0 + group * NT * 8 + t * 8 + 2 * c,
                            row, step, clock.dt, m, diffusion);
    }
  }
}

/// Calls @p action with the (NT, NG) template arguments of the dense-tile kernel for @p fields
/// fields per block.
template <class Action>
auto with_dense_fields(int fields, Action&& action) {
  switch (fields) {
    case 16: return action(std::integral_constant<int, 1>{}, std::integral_constant<int, 2>{});
    case 32: return action(std::integral_constant<int, 2>{}, std::integral_constant<int, 2>{});
    case 64: return action(std::integral_constant<int, 2>{}, std::integral_constant<int, 4>{});
    default: throw DeviceError("cuda simulator: no dense-tile kernel for " + std::to_string(fields) + " fields per block");
  }
}

}  // namespace

/// The halo's state, K × (F + 8) floats for the widest halo, or the partial sums of
/// kDenseSplit − 1 groups of warps (F × 32 floats each) if more.
long dense_tile_shared_bytes(int fields, long max_steps) {
  return std::max(max_steps * 8 * (fields + 8), (kDenseSplit - 1) * fields * 32L) * static_cast<long>(sizeof(float));
}

void allow_dense_tile_shared_memory(int fields, long bytes) {
  with_dense_fields(fields, [&](auto nt, auto ng) {
    CARDIOBO_CUDA_CHECK(cudaFuncSetAttribute(dense_tile_euler_step<nt(), ng()>, cudaFuncAttributeMaxDynamicSharedMemorySize,
                                             static_cast<int>(bytes)));
  });
}

void launch_dense_step(int fields, const OperatorView& op, const DenseTileView& tiles, const StateView& s,
                       const Clock& clock, const ModelConstants& m, long max_steps, cudaStream_t stream) {
  with_dense_fields(fields, [&](auto nt, auto ng) {
    const dim3 grid(static_cast<unsigned>((op.nodes + kSliceRows - 1) / kSliceRows), static_cast<unsigned>(s.padded_fields / fields));
    dense_tile_euler_step<nt(), ng()><<<grid, 64 * ng() * kDenseSplit, dense_tile_shared_bytes(fields, max_steps), stream>>>(op, tiles, s, clock, m);
    CARDIOBO_CUDA_CHECK_LAUNCH();
  });
}

}  // namespace cardiobo::cuda::detail
