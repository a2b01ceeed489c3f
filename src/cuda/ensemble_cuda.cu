// The CUDA ensemble simulator: the CPU backend's model (forward Euler, diffusion and reaction
// fused in one sweep) on a GPU.
//
// Layout. Nodes are reordered so that every 32 consecutive nodes form a compact cluster (a
// "slice", cardiobo/sliced_operator.hpp); the state is node-major N × B' (B' = B padded to a
// multiple of the fields F one thread block handles). A block owns one slice and F fields: it
// first stages the state of the slice's halo — the distinct stencil columns of its 32 rows, about
// a tenth of its 32 × nnz gathers — into shared memory, then every thread computes P fields of one
// row from there, with the operator streamed in SELL-32 order (coalesced, 16-bit halo indices).
// So each non-zero costs one shared-memory load per P fields instead of an L2 gather per field.
//
// Time. One kernel per step; the steps of a sampling period, the cuBLAS ECG product Y = H u and
// its copy into the ECG record are captured once in a CUDA graph and replayed, so a step costs a
// graph node rather than a host launch. The kernels find the step number in a device counter
// that the graph advances, which is what lets one graph serve every period.
//
// Small hearts with few fields are bound by latency, not bandwidth: there a "resident" plan runs
// a whole sampling period in one kernel on a thread-block cluster that keeps the state in shared
// memory (resident_euler_period); a model of both paths' step times picks one (choose_resident_plan).
// Launches too small to fill the SMs split each row over several threads, and halos too wide to
// stage (large hearts, many fields) are read through L1 instead (gathered_euler_step); the rules
// are in step_rules.hpp. Many fields at once can instead take each slice's operator as a dense
// tile on the tensor cores (dense_tile_euler_step, 3×TF32), reached through StepPath::DenseTiles.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <type_traits>

#include <cooperative_groups.h>
#include <math_constants.h>

#include "cardiobo/backend.hpp"
#include "cardiobo/error.hpp"
#include "cardiobo/log.hpp"
#include "cardiobo/progress.hpp"
#include "cardiobo/sliced_operator.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_buffer.hpp"
#include "cuda/device_query.hpp"
#include "cuda/ensemble_cuda.hpp"
#include "cuda/step_rules.hpp"

namespace cardiobo::cuda {

namespace {

constexpr int kSliceRows = 32;
/// Shared memory a block may use for its halo: two blocks per SM still fit in H100's 228 KB.
constexpr long kMaxHaloBytes = 100 * 1024;
/// Bytes of the sliced operator per stored entry: a float value and a 16-bit halo index.
constexpr long kSliceEntryBytes = sizeof(float) + sizeof(std::uint16_t);

struct ModelConstants {
  float k, epsilon0, mu1, mu2, epsilon_constant;
  int constant_epsilon;
};

struct OperatorView {
  const std::int32_t* halo_start;
  const std::int32_t* halo_nodes;
  const std::int64_t* entry_start;
  const float* values;
  const std::uint16_t* local_columns;
  const std::int32_t* row_nonzeros;
  int nodes;
};

struct DenseTileView {
  const std::int64_t* tile_start;
  const std::int32_t* steps;
  const float* values;
};

struct StateView {
  float* u_even;        ///< the state at even steps
  float* u_odd;         ///< the state at odd steps
  float* v;
  const float* theta;
  float* activation;
  float* repolarisation;
  const int* stimulus_first;  ///< first step with stimulus current
  const int* stimulus_last;   ///< first step without it again
  const float* amplitude;
  int padded_fields;
};

struct Clock {
  const long* step_counter;  ///< steps completed before this graph replay (or direct launch series)
  int local_step;            ///< offset of this launch within it
  float dt;
};

template <int P>
__device__ __forceinline__ void load_fields(const float* p, float (&x)[P]) {
  if constexpr (P == 4) {
    const float4 q = *reinterpret_cast<const float4*>(p);
    x[0] = q.x, x[1] = q.y, x[2] = q.z, x[3] = q.w;
  } else if constexpr (P == 2) {
    const float2 q = *reinterpret_cast<const float2*>(p);
    x[0] = q.x, x[1] = q.y;
  } else {
    x[0] = *p;
  }
}

template <int P>
__device__ __forceinline__ void store_fields(float* p, const float (&x)[P]) {
  if constexpr (P == 4) {
    *reinterpret_cast<float4*>(p) = make_float4(x[0], x[1], x[2], x[3]);
  } else if constexpr (P == 2) {
    *reinterpret_cast<float2*>(p) = make_float2(x[0], x[1]);
  } else {
    *p = x[0];
  }
}

/// One forward-Euler step of the Aliev & Panfilov 1996 model at one node-field (the CPU
/// backend's formula, cardiobo/aliev_panfilov.hpp): returns the next u and advances @p v.
__device__ __forceinline__ float aliev_panfilov_update(float u, float& v, float theta, float current, float diffusion,
                                                       const ModelConstants& m, float dt) {
  const float du = -m.k * u * (u - theta) * (u - 1.0f) - u * v + current;
  const float epsilon = m.constant_epsilon ? m.epsilon_constant : m.epsilon0 + m.mu1 * v / (u + m.mu2);
  const float dv = epsilon * (-v - m.k * u * (u - theta - 1.0f));
  v = v + dt * dv;
  return u + dt * (diffusion + du);
}

/// Records the first upward crossing of u = 0.5 (activation) and the downward one after it
/// (repolarisation), interpolated within the step from @p t to t + dt; true when one was recorded.
__device__ __forceinline__ bool track_crossings(float u, float u_next, float t, float dt, float& activation,
                                                float& repolarisation) {
  if (u < 0.5f && u_next >= 0.5f && isnan(activation)) {
    activation = t + dt * (0.5f - u) / (u_next - u);
    return true;
  }
  if (u >= 0.5f && u_next < 0.5f && !isnan(activation) && isnan(repolarisation)) {
    repolarisation = t + dt * (u - 0.5f) / (u - u_next);
    return true;
  }
  return false;
}

/// Copies the state of a slice's halo into shared memory: node k of @p halo_nodes (k < @p halo;
/// zeros for k in [halo, rows)) to @p halo_state[k·Stride], as Chunks chunks of P fields from
/// field @p field0 on. Eight independent gathers in flight per thread: one at a time, the staging
/// is a chain of L2 round trips and costs more than the products that follow.
template <int P, int Chunks>
__device__ __forceinline__ void stage_halo(const float* __restrict__ u, int padded_fields, int field0,
                                           const std::int32_t* __restrict__ halo_nodes, int halo, int rows, int stride,
                                           float* halo_state) {
  constexpr int kInFlight = 8;
  const int items = rows * Chunks;
  for (int base = threadIdx.x; base < items; base += kInFlight * blockDim.x) {
    int node[kInFlight];
#pragma unroll
    for (int j = 0; j < kInFlight; ++j) {
      const int index = base + j * blockDim.x, k = index / Chunks;
      node[j] = index < items && k < halo ? halo_nodes[k] : -1;
    }
    float x[kInFlight][P];
#pragma unroll
    for (int j = 0; j < kInFlight; ++j) {
      const int chunk = (base + j * blockDim.x) % Chunks;
      if (node[j] >= 0) {
        load_fields<P>(u + static_cast<long>(node[j]) * padded_fields + field0 + chunk * P, x[j]);
      } else {
#pragma unroll
        for (int p = 0; p < P; ++p) x[j][p] = 0.0f;
      }
    }
#pragma unroll
    for (int j = 0; j < kInFlight; ++j) {
      const int index = base + j * blockDim.x;
      if (index < items) store_fields<P>(halo_state + (index / Chunks) * stride + (index % Chunks) * P, x[j]);
    }
  }
  __syncthreads();
}

/// The Euler step of P consecutive node-fields of @p row at @p index, given their diffusion terms
/// (the rows' products with u): reaction, stimulus, and the activation/repolarisation record.
template <int P>
__device__ __forceinline__ void update_node_fields(const StateView& s, const float* __restrict__ u, float* __restrict__ u_next,
                                                   long index, int row, long step, float dt, const ModelConstants& m,
                                                   const float (&diffusion)[P]) {
  const float t = static_cast<float>(step) * dt;
  const float current = (step >= s.stimulus_first[row] && step < s.stimulus_last[row]) ? s.amplitude[row] : 0.0f;
  float ui[P], vi[P], th[P], un[P], act[P], rep[P];
  load_fields<P>(u + index, ui);
  load_fields<P>(s.v + index, vi);
  load_fields<P>(s.theta + index, th);
  load_fields<P>(s.activation + index, act);
  load_fields<P>(s.repolarisation + index, rep);
  bool crossed = false;
#pragma unroll
  for (int p = 0; p < P; ++p) {
    un[p] = aliev_panfilov_update(ui[p], vi[p], th[p], current, diffusion[p], m, dt);
    crossed |= track_crossings(ui[p], un[p], t, dt, act[p], rep[p]);
  }
  store_fields<P>(u_next + index, un);
  store_fields<P>(s.v + index, vi);
  if (crossed) {
    store_fields<P>(s.activation + index, act);
    store_fields<P>(s.repolarisation + index, rep);
  }
}

/// Adds one row's product with the halo state to @p diffusion: groups [@p first, @p groups) of
/// four consecutive non-zeros in steps of S (SELL order: group g of the row at g·@p pitch; one
/// 16-byte load of values and one 8-byte load of halo indices each, sliced_operator.hpp);
/// @p fetch(j, x) loads the P fields of halo column j into x.
///
/// An operator held in L2 is loaded software-pipelined: the next two groups are loaded while the
/// current two are summed. Unrolled without it, every iteration issued its loads and then waited
/// out their L2 latency before its first multiply-add (Nsight Compute, 1.2 k × 256, session 6: 13%
/// of all stall samples on that first use, 39% long-scoreboard in all), once per four groups.
/// Where the staged kernel's operator is @p Streamed from DRAM each step (larger than L2), the
/// unrolled loop, which issues four groups' loads before their sums, is faster: DRAM's latency
/// takes more bytes in flight than two groups ahead hold (H200, 250 k × 4: 92.8 against 107.1 ms
/// for 320 steps, docs/performance.md). The L1 gather is the other way round (its steps 4.7% and
/// 7.5% slower unrolled at 250 k × 8 and × 16, same card), so it stays pipelined.
template <int P, int S, bool Streamed, class Fetch>
__device__ __forceinline__ void sell_row_product_with(const float4* __restrict__ values, const uint2* __restrict__ columns,
                                                      int pitch, int first, int groups, Fetch&& fetch,
                                                      float (&diffusion)[P]) {
  auto accumulate = [&](float a, unsigned column) {
    float x[P];
    fetch(column, x);
#pragma unroll
    for (int p = 0; p < P; ++p) diffusion[p] = fmaf(a, x[p], diffusion[p]);
  };
  auto accumulate_group = [&](const float4& a, const uint2& c) {
    accumulate(a.x, c.x & 0xffffu);
    accumulate(a.y, c.x >> 16);
    accumulate(a.z, c.y & 0xffffu);
    accumulate(a.w, c.y >> 16);
  };
  if constexpr (Streamed) {
#pragma unroll 4
    for (int g = first; g < groups; g += S) accumulate_group(values[g * pitch], columns[g * pitch]);
  } else {
    constexpr int kPair = 2 * S;
    float4 a0{}, a1{};
    uint2 c0{}, c1{};
    if (first < groups) a0 = values[first * pitch], c0 = columns[first * pitch];
    if (first + S < groups) a1 = values[(first + S) * pitch], c1 = columns[(first + S) * pitch];
    for (int g = first; g < groups; g += kPair) {
      const int next = g + kPair;
      float4 next_a0{}, next_a1{};
      uint2 next_c0{}, next_c1{};
      if (next < groups) next_a0 = values[next * pitch], next_c0 = columns[next * pitch];
      if (next + S < groups) next_a1 = values[(next + S) * pitch], next_c1 = columns[(next + S) * pitch];
      accumulate_group(a0, c0);
      if (g + S < groups) accumulate_group(a1, c1);
      a0 = next_a0, c0 = next_c0, a1 = next_a1, c1 = next_c1;
    }
  }
}

/// sell_row_product_with for a staged halo: the P fields of halo column j at
/// @p halo_state[j·Stride + @p offset].
template <int P, int Stride, int S, bool Streamed>
__device__ __forceinline__ void sell_row_product(const float4* __restrict__ values, const uint2* __restrict__ columns,
                                                 int pitch, int first, int groups, const float* halo_state,
                                                 int offset, float (&diffusion)[P]) {
  sell_row_product_with<P, S, Streamed>(
      values, columns, pitch, first, groups,
      [&](unsigned column, float (&x)[P]) { load_fields<P>(halo_state + column * Stride + offset, x); }, diffusion);
}

/// One forward-Euler step of F = P·T fields of one slice: block = 32 rows × S × T threads, thread
/// (row, split, lane) holding fields [lane·P, lane·P + P) and summing every S-th group of the
/// row's non-zeros. Splitting the row shortens each thread's chain of operator loads S-fold and
/// multiplies the warps that hide them (the step is latency-bound where the problem fills a
/// fraction of the card's thread slots: docs/performance.md). The T lanes of a (row, split) are
/// adjacent, so that the eight threads of a quarter-warp read one halo node's 32 consecutive
/// floats. With the splits adjacent instead (session 5: 17–43% slower than one thread per row
/// from B = 32 to 256; this layout: ±2% there, session 6), a quarter-warp reads two nodes' fields
/// on the same banks — our reading: the product's shared-memory wavefronts double.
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

/// One forward-Euler step as sliced_euler_step with S = 1, but the halo's state read where it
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

/// One forward-Euler step of F = 8·NT·NG fields of one slice with the operator as a dense tile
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

/// A whole sampling period of P ≤ 4 fields on one thread-block cluster, which keeps the state on
/// chip between steps. Block b of the cluster owns rows [b·R, (b+1)·R) (one "slice" of the
/// operator sliced with R rows) and holds their u in shared memory, double-buffered; v, θ, the
/// stimulus window and the activation/repolarisation times stay in each thread's registers. A
/// step gathers the block's halo from the owners' shared memory (distributed shared memory,
/// Hopper), applies the operator from there, and updates its rows in place; one cluster barrier
/// per step orders a step's writes before the next step's reads. S threads share a row, each
/// summing every S-th group of its non-zeros, so that the chain of dependent loads per thread is
/// S times shorter — a small heart's step is bound by that chain, not by bandwidth
/// (docs/simulation.md). Compared with one kernel per step this removes the per-step launch, the
/// state's round trip through L2 and the halo's L2 gathers.
constexpr int kMaxResidentThreads = 1024;

/// Register budget: P = 4 needs ~100 registers a thread, so at most 512 threads a block.
constexpr int resident_thread_limit(int fields) { return fields == 4 ? 512 : kMaxResidentThreads; }

template <int P, int S>
__global__ void __launch_bounds__(resident_thread_limit(P))
    resident_euler_period(OperatorView op, StateView s, Clock clock, ModelConstants m, int rows, int steps) {
#if defined(__CUDA_ARCH__) && __CUDA_ARCH__ < 900
  // Thread-block clusters need compute capability 9.0: choose_resident_plan plans none below it.
  __trap();
#else
  // Shared memory: own u (2 × rows × P floats), the halo's state (halo × P), its sources (halo ints).
  extern __shared__ float shared[];
  namespace cg = cooperative_groups;
  cg::cluster_group cluster = cg::this_cluster();
  const int rank = static_cast<int>(cluster.block_rank());
  const int halo0 = op.halo_start[rank];
  const int halo = op.halo_start[rank + 1] - halo0;
  float* const halo_state = shared + 2 * rows * P;
  int* const halo_source = reinterpret_cast<int*>(halo_state + halo * P);
  // Owner block (low 4 bits, C ≤ 16) and float offset in its u buffer of every halo node.
  for (int h = threadIdx.x; h < halo; h += blockDim.x) {
    const int node = op.halo_nodes[halo0 + h];
    const int owner = node / rows;
    halo_source[h] = ((node - owner * rows) * P) << 4 | owner;
  }
  const int split = threadIdx.x % S, r = threadIdx.x / S;
  const int row = rank * rows + r;
  // The block is rounded up to whole warps (the row split's shuffles need them); threads past
  // its rows only take part in the gathers and barriers.
  const bool owns = r < rows && split == 0;
  const bool active = r < rows && row < op.nodes;
  const long step0 = *clock.step_counter + clock.local_step;
  const long index = static_cast<long>(row) * s.padded_fields + blockIdx.y * P;
  float ui[P] = {}, vi[P] = {}, th[P] = {}, act[P], rep[P];
#pragma unroll
  for (int p = 0; p < P; ++p) act[p] = rep[p] = CUDART_NAN_F;
  int stimulus_first = 0, stimulus_last = 0;
  float amplitude = 0.0f;
  if (active) {
    load_fields<P>(((step0 & 1) ? s.u_odd : s.u_even) + index, ui);
    load_fields<P>(s.v + index, vi);
    load_fields<P>(s.theta + index, th);
    load_fields<P>(s.activation + index, act);
    load_fields<P>(s.repolarisation + index, rep);
    stimulus_first = s.stimulus_first[row];
    stimulus_last = s.stimulus_last[row];
    amplitude = s.amplitude[row];
  }
  if (owns) store_fields<P>(shared + r * P, ui);
  const int groups = active ? op.row_nonzeros[row] / 4 : 0;
  const float4* __restrict__ values = reinterpret_cast<const float4*>(op.values + op.entry_start[rank]) + r;
  const uint2* __restrict__ columns = reinterpret_cast<const uint2*>(op.local_columns + op.entry_start[rank]) + r;
  cluster.sync();

  for (int k = 0; k < steps; ++k) {
    const long step = step0 + k;
    float* const current_u = shared + (k & 1) * rows * P;
    float* const next_u = shared + ((k + 1) & 1) * rows * P;
    constexpr int kInFlight = 4;
    for (int base = threadIdx.x; base < halo; base += kInFlight * blockDim.x) {
      float x[kInFlight][P];
#pragma unroll
      for (int j = 0; j < kInFlight; ++j) {
        const int entry = base + j * blockDim.x;
        if (entry < halo) {
          const int source = halo_source[entry];
          load_fields<P>(cluster.map_shared_rank(current_u, source & 15) + (source >> 4), x[j]);
        }
      }
#pragma unroll
      for (int j = 0; j < kInFlight; ++j) {
        const int entry = base + j * blockDim.x;
        if (entry < halo) store_fields<P>(halo_state + entry * P, x[j]);
      }
    }
    __syncthreads();

    float diffusion[P] = {};
    sell_row_product<P, P, S, false>(values, columns, rows, split, groups, halo_state, 0, diffusion);
    // The S partial sums of a row sit in S consecutive lanes; every lane ends with the total.
#pragma unroll
    for (int width = S / 2; width > 0; width /= 2) {
#pragma unroll
      for (int p = 0; p < P; ++p) diffusion[p] += __shfl_xor_sync(0xffffffffu, diffusion[p], width, S);
    }
    const float t = static_cast<float>(step) * clock.dt;
    const float current = (step >= stimulus_first && step < stimulus_last) ? amplitude : 0.0f;
#pragma unroll
    for (int p = 0; p < P; ++p) {
      const float un = aliev_panfilov_update(ui[p], vi[p], th[p], current, diffusion[p], m, clock.dt);
      track_crossings(ui[p], un, t, clock.dt, act[p], rep[p]);
      ui[p] = un;
    }
    if (owns) store_fields<P>(next_u + r * P, ui);
    // Every block has read this step's u (its halo) and written the next before any block reads
    // the next or overwrites this one.
    cluster.sync();
  }
  if (active && owns) {
    store_fields<P>((((step0 + steps) & 1) ? s.u_odd : s.u_even) + index, ui);
    store_fields<P>(s.v + index, vi);
    store_fields<P>(s.activation + index, act);
    store_fields<P>(s.repolarisation + index, rep);
  }
#endif
}

/// Writes the ECG of the sample just computed (scratch: Yᵀ, B × L column-major, lead l of field b
/// at l·B + b) into the record in the result's layout B × T × L (field b, sample s, lead l at
/// (b·T + s)·L + l), so that the record comes back to the host as it is. Transposed on the host
/// instead, each value was a scattered write (16 ns a value on the 2-core CI machine: 0.2 s for
/// 1 024 fields × 101 samples × 120 leads).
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
// host, every node-field was a scattered access (about 17 ms a run of 250 k nodes × 4 fields on
// the H200's host, docs/performance.md), where the device does it at its own bandwidth and the
// host only copies contiguous arrays.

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

/// find_non_finite's "nothing found" (what a memset of 0xff bytes writes).
constexpr unsigned long long kNoFailure = ~0ULL;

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

/// Fields per block F: the least estimated cost padded(B) · (1 + 2/F) — padding B to a multiple of
/// F computes dead fields, while each non-zero's operator load (6 B, plus the loop) is shared by
/// the F fields and costs about two 4-byte state loads from shared memory — among the F whose
/// halo fits kMaxHaloBytes.
int fields_per_block(long fields, long max_halo) {
  int best = 1;
  double best_cost = 3.0 * static_cast<double>(fields);
  for (int f : {2, 4, 8, 16, 32}) {
    if (max_halo * f * static_cast<long>(sizeof(float)) > kMaxHaloBytes) break;
    const double cost = static_cast<double>((fields + f - 1) / f * f) * (1.0 + 2.0 / f);
    if (cost < best_cost) best = f, best_cost = cost;
  }
  return best;
}

/// The per-step kernel's shape: F fields per block (P·T), S threads per row, and whether the
/// operator streams from DRAM (sell_row_product_with).
struct StepShape {
  int fields = 1;
  int split = 1;
  bool streamed = false;
};

/// Calls @p action with the (P, T, S, Streamed) template arguments of @p shape.
template <class Action>
auto with_step_kernel(const StepShape& shape, Action&& action) {
  auto streamed = [&](auto p, auto t, auto split) {
    return shape.streamed ? action(p, t, split, std::true_type{}) : action(p, t, split, std::false_type{});
  };
  auto split = [&](auto p, auto t) {
    switch (shape.split) {
      case 1: return streamed(p, t, std::integral_constant<int, 1>{});
      case 2: return streamed(p, t, std::integral_constant<int, 2>{});
      case 4: return streamed(p, t, std::integral_constant<int, 4>{});
      case 8:
        if constexpr (t() * 8 <= 32) return streamed(p, t, std::integral_constant<int, 8>{});  // a row's threads share a warp
        [[fallthrough]];
      default:
        throw DeviceError("cuda simulator: no kernel for " + std::to_string(shape.fields) + " fields per block and " +
                          std::to_string(shape.split) + " threads per row");
    }
  };
  switch (shape.fields) {
    case 1: return split(std::integral_constant<int, 1>{}, std::integral_constant<int, 1>{});
    case 2: return split(std::integral_constant<int, 2>{}, std::integral_constant<int, 1>{});
    case 4: return split(std::integral_constant<int, 4>{}, std::integral_constant<int, 1>{});
    case 8: return split(std::integral_constant<int, 4>{}, std::integral_constant<int, 2>{});
    case 16: return split(std::integral_constant<int, 4>{}, std::integral_constant<int, 4>{});
    case 32: return split(std::integral_constant<int, 4>{}, std::integral_constant<int, 8>{});
    default: throw DeviceError("cuda simulator: no kernel for " + std::to_string(shape.fields) + " fields per block");
  }
}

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

void launch_gathered_step(int fields, const OperatorView& op, const StateView& s, const Clock& clock, const ModelConstants& m,
                          cudaStream_t stream) {
  with_step_kernel(StepShape{fields, 1}, [&](auto p, auto t, auto, auto) {
    const dim3 grid(static_cast<unsigned>((op.nodes + kSliceRows - 1) / kSliceRows), static_cast<unsigned>(s.padded_fields / fields));
    gathered_euler_step<p(), t()><<<grid, kSliceRows * t(), 0, stream>>>(op, s, clock, m);
    CARDIOBO_CUDA_CHECK_LAUNCH();
  });
}

/// Lets every per-step kernel variant use up to kMaxHaloBytes of dynamic shared memory (above the
/// 48 KB default); once per simulator, outside any graph capture.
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

/// The occupancy of the per-step kernel of @p shape with @p halo_bytes of shared memory a block.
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

/// A cluster-resident plan: C blocks of R rows per cluster, F fields per cluster.
struct ResidentPlan {
  int cluster = 0;  ///< 0: no resident plan, one kernel per step
  int rows = 0;
  int fields = 1;
  int split = 1;    ///< threads per row
  long shared_bytes = 0;
  double step_microseconds = 0.0;  ///< modelled (choose_resident_plan)
  /// Threads of a block: its rows × S, rounded up to whole warps.
  long threads() const { return (static_cast<long>(rows) * split + 31) / 32 * 32; }
};

cudaLaunchConfig_t resident_config(const ResidentPlan& plan, long padded_fields, cudaStream_t stream,
                                   cudaLaunchAttribute* attribute) {
  cudaLaunchConfig_t config{};
  config.gridDim = dim3(static_cast<unsigned>(plan.cluster), static_cast<unsigned>(padded_fields / plan.fields));
  config.blockDim = dim3(static_cast<unsigned>(plan.threads()));
  config.dynamicSmemBytes = static_cast<size_t>(plan.shared_bytes);
  config.stream = stream;
  attribute->id = cudaLaunchAttributeClusterDimension;
  attribute->val.clusterDim.x = static_cast<unsigned>(plan.cluster);
  attribute->val.clusterDim.y = 1;
  attribute->val.clusterDim.z = 1;
  config.attrs = attribute;
  config.numAttrs = 1;
  return config;
}

/// Clusters of @p plan that the device runs at once (0: the plan cannot be launched), after
/// allowing the kernel the device's shared memory per block and, for C > 8, a non-portable
/// cluster size (attributes of the kernel, so the same for every plan).
template <int P, int S>
int resident_capacity(const ResidentPlan& plan, long padded_fields, long shared_limit) {
  auto kernel = resident_euler_period<P, S>;
  CARDIOBO_CUDA_CHECK(cudaFuncSetAttribute(kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, static_cast<int>(shared_limit)));
  if (plan.cluster > 8) CARDIOBO_CUDA_CHECK(cudaFuncSetAttribute(kernel, cudaFuncAttributeNonPortableClusterSizeAllowed, 1));
  cudaLaunchAttribute attribute{};
  const cudaLaunchConfig_t config = resident_config(plan, padded_fields, nullptr, &attribute);
  int clusters = 0;
  if (cudaOccupancyMaxActiveClusters(&clusters, kernel, &config) != cudaSuccess) {
    cudaGetLastError();  // an unsupported shape is an answer here, not a failure
    return 0;
  }
  return clusters;
}

template <int P, int S>
void launch_resident(const ResidentPlan& plan, const OperatorView& op, const StateView& s, const Clock& clock,
                     const ModelConstants& m, int steps, cudaStream_t stream) {
  cudaLaunchAttribute attribute{};
  const cudaLaunchConfig_t config = resident_config(plan, s.padded_fields, stream, &attribute);
  CARDIOBO_CUDA_CHECK(cudaLaunchKernelEx(&config, resident_euler_period<P, S>, op, s, clock, m, plan.rows, steps));
}

/// Calls @p action with a resident plan's fields P and row split S as template arguments.
template <class Action>
auto with_resident_kernel(const ResidentPlan& plan, Action&& action) {
  auto split = [&](auto p) {
    switch (plan.split) {
      case 1: return action(p, std::integral_constant<int, 1>{});
      case 2: return action(p, std::integral_constant<int, 2>{});
      case 4: return action(p, std::integral_constant<int, 4>{});
      case 8: return action(p, std::integral_constant<int, 8>{});
      default: throw DeviceError("cuda simulator: no kernel for " + std::to_string(plan.split) + " threads per row");
    }
  };
  switch (plan.fields) {
    case 1: return split(std::integral_constant<int, 1>{});
    case 2: return split(std::integral_constant<int, 2>{});
    case 4: return split(std::integral_constant<int, 4>{});
    default: throw DeviceError("cuda simulator: no resident kernel for " + std::to_string(plan.fields) + " fields");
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

/// Shared memory of a dense-tile block: the halo's state, K × (F + 8) floats for the widest halo,
/// or the partial sums of kDenseSplit − 1 groups of warps (F × 32 floats each) if more.
long dense_tile_shared_bytes(int fields, long max_steps) {
  return std::max(max_steps * 8 * (fields + 8), (kDenseSplit - 1) * fields * 32L) * static_cast<long>(sizeof(float));
}

void launch_dense_step(int fields, const OperatorView& op, const DenseTileView& tiles, const StateView& s,
                       const Clock& clock, const ModelConstants& m, long max_steps, cudaStream_t stream) {
  with_dense_fields(fields, [&](auto nt, auto ng) {
    const dim3 grid(static_cast<unsigned>((op.nodes + kSliceRows - 1) / kSliceRows), static_cast<unsigned>(s.padded_fields / fields));
    dense_tile_euler_step<nt(), ng()><<<grid, 64 * ng() * kDenseSplit, dense_tile_shared_bytes(fields, max_steps), stream>>>(op, tiles, s, clock, m);
    CARDIOBO_CUDA_CHECK_LAUNCH();
  });
}

/// Wall time of a run's phases, logged at debug level (--verbose): what a run costs beyond its
/// steps (docs/performance.md). Each mark waits for the stream, so it is active only when the
/// message will be shown.
class RunPhases {
 public:
  RunPhases(cudaStream_t stream, bool active) : stream_(stream), active_(active), last_(std::chrono::steady_clock::now()) {}
  /// Ends the phase @p name here.
  void mark(const std::string& name) {
    if (!active_) return;
    CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_));
    const auto now = std::chrono::steady_clock::now();
    char part[96];
    std::snprintf(part, sizeof part, "%s%s %.2f ms", summary_.empty() ? "" : ", ", name.c_str(),
                  std::chrono::duration<double, std::milli>(now - last_).count());
    summary_ += part;
    last_ = now;
  }
  void log(const std::string& label) const {
    if (active_) log_debug(label + ": " + summary_);
  }

 private:
  cudaStream_t stream_;
  bool active_;
  std::chrono::steady_clock::time_point last_;
  std::string summary_;
};

/// The first step s whose time s·dt is at or after @p time, by the CPU backend's own test (the
/// double product s·dt against the double time), so that both backends switch the stimulus on and
/// off at the same step; INT_MAX for a stimulus that never comes.
int first_step_at_or_after(double time, double dt) {
  if (!(time < std::numeric_limits<int>::max() * dt)) return std::numeric_limits<int>::max();
  long step = std::max(0L, static_cast<long>(std::ceil(time / dt)) - 1);
  while (static_cast<double>(step) * dt < time) ++step;
  while (step > 0 && static_cast<double>(step - 1) * dt >= time) --step;
  return static_cast<int>(step);
}

std::vector<int> step_windows(const std::vector<double>& times, const std::vector<long>& order, double dt) {
  std::vector<int> out(order.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = first_step_at_or_after(times[static_cast<size_t>(order[k])], dt);
  return out;
}

std::vector<float> permuted(const std::vector<double>& values, const std::vector<long>& order) {
  std::vector<float> out(order.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = static_cast<float>(values[static_cast<size_t>(order[k])]);
  return out;
}

/// A sliced operator and its copy on the device.
struct DeviceOperator {
  SlicedOperator host;
  DeviceBuffer<std::int32_t> halo_start, halo_nodes;
  DeviceBuffer<std::int64_t> entry_start;
  DeviceBuffer<float> values;
  DeviceBuffer<std::uint16_t> local_columns;
  DeviceBuffer<std::int32_t> row_nonzeros;

  explicit DeviceOperator(SlicedOperator sliced)
      : host(std::move(sliced)), halo_start(host.halo_start), halo_nodes(host.halo_nodes), entry_start(host.entry_start),
        values(host.values), local_columns(host.local_columns), row_nonzeros(host.row_nonzeros) {}
  OperatorView view() const {
    return {halo_start.data(), halo_nodes.data(), entry_start.data(), values.data(), local_columns.data(),
            row_nonzeros.data(), static_cast<int>(host.nodes)};
  }
};

/// The dense tiles of the 32-row slices and their copy on the device.
struct DeviceDenseTiles {
  DenseSliceTiles host;
  DeviceBuffer<std::int64_t> tile_start;
  DeviceBuffer<std::int32_t> steps;
  DeviceBuffer<float> values;

  explicit DeviceDenseTiles(DenseSliceTiles tiles)
      : host(std::move(tiles)), tile_start(host.tile_start), steps(host.steps), values(host.values) {}
  DenseTileView view() const { return {tile_start.data(), steps.data(), values.data()}; }
};

class CudaEnsembleSimulator final : public EnsembleSimulator {
 public:
  CudaEnsembleSimulator(const SimulationProblem& problem, int ordinal, StepPath kernel)
      : problem_(problem), ordinal_(ordinal), kernel_(kernel) {
    CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
    const long n = problem.nodes();
    std::vector<long> order(static_cast<size_t>(n));
    for (long k = 0; k < n; ++k) order[static_cast<size_t>(k)] = k;
    if (problem.coordinates.rows() == n) order = locality_order(problem.coordinates, kSliceRows);
    sliced_ = std::make_unique<DeviceOperator>(slice_operator(problem.diffusion, order, kSliceRows));
    original_node_ = DeviceBuffer<std::int32_t>(std::vector<std::int32_t>(order.begin(), order.end()));
    first_bad_.grow_to(2);
    stimulus_first_ = DeviceBuffer<int>(step_windows(problem.stimulus.onset, order, problem.dt));
    stimulus_last_ = DeviceBuffer<int>(step_windows(problem.stimulus.end, order, problem.dt));
    amplitude_ = DeviceBuffer<float>(permuted(problem.stimulus.amplitude, order));
    if (problem.leads() > 0) {
      std::vector<float> h(static_cast<size_t>(problem.leads() * n));
      for (long l = 0; l < problem.leads(); ++l) {
        for (long k = 0; k < n; ++k) h[static_cast<size_t>(l * n + k)] = static_cast<float>(problem.transfer(l, order[static_cast<size_t>(k)]));
      }
      transfer_ = DeviceBuffer<float>(h);
    }
    // cuBLAS inside a captured graph must not allocate: it gets its own workspace.
    blas_workspace_ = DeviceBuffer<unsigned char>(4u << 20);
    if (cublasSetStream(blas_.get(), stream_.get()) != CUBLAS_STATUS_SUCCESS ||
        cublasSetWorkspace(blas_.get(), blas_workspace_.data(), blas_workspace_.size()) != CUBLAS_STATUS_SUCCESS) {
      throw DeviceError("cuBLAS: could not bind the simulator's stream and workspace");
    }
    allow_large_halos();
    cudaDeviceProp properties{};
    CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal_));
    name_ = properties.name;
    shared_limit_ = static_cast<long>(properties.sharedMemPerBlockOptin);
    multiprocessors_ = properties.multiProcessorCount;
    operator_streamed_ = sliced_->host.padded_entries() * kSliceEntryBytes > static_cast<long>(properties.l2CacheSize);
    compute_capability_ = compute_capability(ordinal_);
  }

  std::string description() const override {
    return "cuda:" + std::to_string(ordinal_) + " (" + name_ + ", float32, " + plan_description_ + ")";
  }

  NodeStepCost cost_per_node_step(long fields) const override {
    const double per_row = static_cast<double>(sliced_->host.nonzeros) / static_cast<double>(sliced_->host.nodes);
    const double flops = 2.0 * per_row + kReactionFlopsPerNodeStep;
    // The operator (4-byte value + 2-byte halo index per non-zero) is read once per launch and
    // shared by the fields; per node-field: u, v read and written, θ, activation, repolarisation read.
    const double per_launch = per_row * kSliceEntryBytes / static_cast<double>(fields) + 7.0 * sizeof(float);
    if (dense_fields_ > 0) {
      // The tile (4 bytes per entry of 32 × K per slice) once per step for all fields.
      const double tile_per_row = 4.0 * static_cast<double>(dense_tiles_->host.values.size()) / static_cast<double>(problem_.nodes());
      return {tile_per_row / static_cast<double>(fields) + 7.0 * sizeof(float), 2.0 * tile_per_row / 4.0 + kReactionFlopsPerNodeStep,
              "dense slice tiles (float, 32 × halo) once per step for all fields; u, v read and written, θ, activation, "
              "repolarisation read"};
    }
    if (plan_.cluster > 0) {
      return {per_launch / static_cast<double>(problem_.steps_per_sample()), flops,
              "resident: operator and state read, state written once per sampling period (" +
                  std::to_string(problem_.steps_per_sample()) + " steps), on chip in between"};
    }
    return {per_launch, flops,
            "sliced operator (float value + 16-bit halo index) once per step for all fields; u, v read and written, θ, "
            "activation, repolarisation read"};
  }

  SimulationResult run(const MatrixRM& theta_in) override;

 private:
  /// y (B × L column-major) = (H u)ᵀ for the state buffer @p u.
  void ecg_product(const float* u, long fields, long padded_fields, float* y);
  /// ecg_product of @p u into the record's sample at step *counter + @p local_step (store_sample).
  void record_sample(const float* u, long fields, long padded_fields, float* scratch, float* ecg, long samples,
                     long local_step);

  SimulationProblem problem_;
  int ordinal_;
  StepPath kernel_;
  std::string name_;
  /// The best resident plan for @p fields fields (cluster 0 when none fits), building the
  /// operator sliced for its block rows on first use.
  ResidentPlan choose_resident_plan(long fields);
  /// Steps [@p local_step, @p local_step + @p count) of the current launch series.
  void advance(const StateView& state, long local_step, long count);

  /// Fields per block of the dense-tile kernel for @p fields fields (building the tiles on first
  /// use); DeviceError when its shared memory does not fit.
  int choose_dense_fields(long fields);

  std::unique_ptr<DeviceOperator> sliced_;                       ///< 32-row slices, the per-step kernel's
  std::unique_ptr<DeviceDenseTiles> dense_tiles_;                ///< the same slices as dense tiles
  int dense_fields_ = 0;                                         ///< fields per dense-tile block; 0: not used
  std::map<int, std::unique_ptr<DeviceOperator>> resident_ops_;  ///< by block rows
  std::map<long, ResidentPlan> resident_plans_;                  ///< by fields, as chosen
  ResidentPlan plan_;
  int fields_per_block_ = 1;
  int row_split_ = 1;    ///< threads per row of the per-step kernel
  bool gather_ = false;  ///< the per-step kernel reads the halo through L1 (gathered_euler_step)
  bool operator_streamed_ = false;  ///< the sliced operator exceeds L2, so each step reads it from DRAM
  std::string plan_description_ = "no run yet";
  long shared_limit_ = 0;
  int multiprocessors_ = 1;
  int compute_capability_ = 0;  ///< 10·major + minor; resident plans need thread-block clusters (90)
  CudaStream stream_;
  CublasHandle blas_;
  DeviceBuffer<unsigned char> blas_workspace_;
  DeviceBuffer<int> stimulus_first_, stimulus_last_;
  DeviceBuffer<float> amplitude_, transfer_;
  DeviceBuffer<std::int32_t> original_node_;  ///< the problem's index of each node in slice order
  ModelConstants constants_{};
  DeviceBuffer<long> step_counter_{1};
  /// A run's device arrays, kept for the next run (grow_to).
  struct RunArrays {
    DeviceBuffer<float> theta, u_even, u_odd, v, activation, repolarisation;
    DeviceBuffer<float> problem_order;  ///< node-fields on their way in or out, N × B in the problem's order
    DeviceBuffer<float> ecg;      ///< B × T × L
    DeviceBuffer<float> scratch;  ///< one sample's ECG, B × L column-major
    DeviceBuffer<unsigned long long> first_bad{2};
  } run_;
  PinnedBuffer<float> staging_;  ///< θ on the way in; ECG, activation, repolarisation and snapshots on the way out
  PinnedBuffer<unsigned long long> first_bad_;
};

void CudaEnsembleSimulator::ecg_product(const float* u, long fields, long padded_fields, float* y) {
  if (problem_.leads() == 0) return;
  // Row-major Y (L×B) = H (L×N) · U (N×B') restricted to the B real fields is, in cuBLAS's
  // column-major terms, Yᵀ (B×L) = Uᵀ (B×N, leading dimension B') · Hᵀ (N×L).
  const float one = 1.0f, zero = 0.0f;
  if (cublasSgemm(blas_.get(), CUBLAS_OP_N, CUBLAS_OP_N, static_cast<int>(fields), static_cast<int>(problem_.leads()),
                  static_cast<int>(problem_.nodes()), &one, u, static_cast<int>(padded_fields), transfer_.data(),
                  static_cast<int>(problem_.nodes()), &zero, y, static_cast<int>(fields)) != CUBLAS_STATUS_SUCCESS) {
    throw DeviceError("cuBLAS: cublasSgemm failed recording the ECG");
  }
}

void CudaEnsembleSimulator::record_sample(const float* u, long fields, long padded_fields, float* scratch, float* ecg,
                                          long samples, long local_step) {
  ecg_product(u, fields, padded_fields, scratch);
  const long values = fields * problem_.leads();
  store_sample<<<std::max(1L, std::min(64L, (values + 255) / 256)), 256, 0, stream_.get()>>>(
      scratch, ecg, static_cast<int>(fields), static_cast<int>(problem_.leads()), samples, step_counter_.data(),
      static_cast<int>(local_step), static_cast<int>(problem_.steps_per_sample()));
  CARDIOBO_CUDA_CHECK_LAUNCH();
}

void CudaEnsembleSimulator::advance(const StateView& state, long local_step, long count) {
  const auto dt = static_cast<float>(problem_.dt);
  if (dense_fields_ > 0) {
    for (long k = local_step; k < local_step + count; ++k) {
      launch_dense_step(dense_fields_, sliced_->view(), dense_tiles_->view(), state,
                        Clock{step_counter_.data(), static_cast<int>(k), dt}, constants_, dense_tiles_->host.max_steps(),
                        stream_.get());
    }
    return;
  }
  if (plan_.cluster > 0) {
    const DeviceOperator& op = *resident_ops_.at(plan_.rows);
    with_resident_kernel(plan_, [&](auto p, auto split) {
      launch_resident<p(), split()>(plan_, op.view(), state, Clock{step_counter_.data(), static_cast<int>(local_step), dt},
                                    constants_, static_cast<int>(count), stream_.get());
    });
    return;
  }
  if (gather_) {
    for (long k = local_step; k < local_step + count; ++k) {
      launch_gathered_step(fields_per_block_, sliced_->view(), state, Clock{step_counter_.data(), static_cast<int>(k), dt},
                           constants_, stream_.get());
    }
    return;
  }
  for (long k = local_step; k < local_step + count; ++k) {
    launch_step(StepShape{fields_per_block_, row_split_, operator_streamed_}, sliced_->view(), state,
                Clock{step_counter_.data(), static_cast<int>(k), dt}, constants_, sliced_->host.max_halo(), stream_.get());
  }
}

// The model of one resident step, in µs, fitted to the sweeps of docs/performance.md (1.2 k
// nodes, 129 non-zeros a row, H200 and H100). Latency: a block costs a fixed 3.5 µs (halo
// gather, barriers, reaction) plus its chain of ⌈groups/S⌉ operator loads at 0.15 + 0.035·P µs
// each, once per wave of clusters. Throughput: once several blocks share an SM they contend, and
// a step costs at least the fixed part plus 0.6 ns per (group of four non-zeros × field) on each
// SM, whatever the plan's shape.
constexpr double kResidentFixedMicroseconds = 3.5, kResidentPerLoadMicroseconds = 0.15,
                 kResidentPerLoadPerFieldMicroseconds = 0.035, kResidentPerGroupFieldMicroseconds = 6e-4;

ResidentPlan CudaEnsembleSimulator::choose_resident_plan(long fields) {
  // An estimation runs the same batch size a hundred times: plan it once.
  if (const auto known = resident_plans_.find(fields); known != resident_plans_.end()) return known->second;
  if (compute_capability_ < kClusterComputeCapability) return resident_plans_[fields] = ResidentPlan{};
  const long n = problem_.nodes();
  const double groups = static_cast<double>(sliced_->host.padded_entries()) / static_cast<double>(n) / kSliceEntryGroup;
  ResidentPlan best;
  double best_cost = std::numeric_limits<double>::infinity(), best_latency = best_cost;
  // Resident plans give each thread one row's P ≤ 4 fields: with more fields per block the
  // per-step kernel, which streams each operator load to 32 fields, is the faster one (measured).
  for (int cluster : {1, 2, 4, 8, 16}) {
    const int rows = static_cast<int>((n + cluster - 1) / cluster);
    for (int f : {1, 2, 4}) {
      for (int split : {1, 2, 4, 8}) {
        ResidentPlan plan{cluster, rows, f, split, 0};
        if (plan.threads() > resident_thread_limit(f)) continue;
        auto& op = resident_ops_[rows];
        if (!op) op = std::make_unique<DeviceOperator>(slice_operator(problem_.diffusion, sliced_->host.order, rows));
        const long halo = op->host.max_halo();
        plan.shared_bytes = ((2L * rows + halo) * f + halo) * static_cast<long>(sizeof(float));
        if (plan.shared_bytes > shared_limit_) continue;
        const long padded = (fields + f - 1) / f * f;
        const int capacity = with_resident_kernel(
            plan, [&](auto p, auto sp) { return resident_capacity<p(), sp()>(plan, padded, shared_limit_); });
        if (capacity == 0) continue;
        const double waves = std::ceil(static_cast<double>(padded / f) / capacity);
        const double latency = waves * (kResidentFixedMicroseconds + std::ceil(groups / split) * (kResidentPerLoadMicroseconds +
                                                                                                  kResidentPerLoadPerFieldMicroseconds * f));
        const double throughput = kResidentFixedMicroseconds + kResidentPerGroupFieldMicroseconds * groups *
                                                                   static_cast<double>(n * padded) / multiprocessors_;
        const double cost = std::max(latency, throughput);
        // Among plans the throughput term ties, the one of shortest latency.
        if (cost < best_cost || (cost == best_cost && latency < best_latency)) {
          best = plan, best_cost = cost, best_latency = latency;
        }
      }
    }
  }
  best.step_microseconds = best_cost;
  resident_plans_[fields] = best;
  return best;
}

// The per-step kernel's step in µs, fitted to the same sweeps: an 11 µs floor (launch, the
// halo's and the operator's L2 round trips) up to about 5·10⁴ node-fields, then 6.6 µs plus
// 7.6·10⁻⁵ µs per node-field.
constexpr double kPerStepFloorMicroseconds = 11.0, kPerStepFixedMicroseconds = 6.6,
                 kPerStepPerNodeFieldMicroseconds = 7.6e-5;

double per_step_microseconds(long nodes, long fields) {
  return std::max(kPerStepFloorMicroseconds,
                  kPerStepFixedMicroseconds + kPerStepPerNodeFieldMicroseconds * static_cast<double>(nodes * fields));
}

int CudaEnsembleSimulator::choose_dense_fields(long fields) {
  if (!dense_tiles_) dense_tiles_ = std::make_unique<DeviceDenseTiles>(dense_slice_tiles(sliced_->host));
  const long max_steps = dense_tiles_->host.max_steps();
  // As fields_per_block: padding B to a multiple of F against sharing each tile load by F fields.
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int f : {16, 32, 64}) {
    const long bytes = dense_tile_shared_bytes(f, max_steps);
    if (bytes > shared_limit_) break;
    with_dense_fields(f, [&](auto nt, auto ng) {
      CARDIOBO_CUDA_CHECK(cudaFuncSetAttribute(dense_tile_euler_step<nt(), ng()>, cudaFuncAttributeMaxDynamicSharedMemorySize,
                                               static_cast<int>(bytes)));
    });
    const double cost = static_cast<double>((fields + f - 1) / f * f) * (1.0 + 16.0 / f);
    if (cost < best_cost) best = f, best_cost = cost;
  }
  if (best == 0) {
    throw DeviceError("cuda simulator: the dense-tile kernel's halo (" + std::to_string(8 * max_steps) +
                      " columns) does not fit this device's shared memory");
  }
  return best;
}

SimulationResult CudaEnsembleSimulator::run(const MatrixRM& theta_in) {
  CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal_));
  const long n = problem_.nodes();
  validate_theta(theta_in, n, "simulate");
  const long fields = theta_in.cols();
  RunPhases phases(stream_.get(), debug_logging());
  // Automatic takes whichever path's modelled step is shorter: resident plans for few fields of a
  // small heart, the per-step kernel otherwise, reading the halo through L1 where staging it
  // leaves a full card latency-bound (prefer_gather; docs/simulation.md).
  dense_fields_ = kernel_ == StepPath::DenseTiles ? choose_dense_fields(fields) : 0;
  const bool forced_per_step = kernel_ == StepPath::PerStep || kernel_ == StepPath::DenseTiles || kernel_ == StepPath::Gather;
  plan_ = forced_per_step ? ResidentPlan{} : choose_resident_plan(fields);
  if (kernel_ == StepPath::Automatic && plan_.cluster > 0 && plan_.step_microseconds >= per_step_microseconds(n, fields)) {
    plan_ = ResidentPlan{};
  }
  if (kernel_ == StepPath::Resident && compute_capability_ < kClusterComputeCapability) {
    throw DeviceError("cuda simulator: resident plans need thread-block clusters (compute capability 9.0); " + name_ +
                      " has " + std::to_string(compute_capability_ / 10) + "." + std::to_string(compute_capability_ % 10));
  }
  if (kernel_ == StepPath::Resident && plan_.cluster == 0) {
    throw DeviceError("cuda simulator: no resident plan fits " + std::to_string(n) + " nodes × " + std::to_string(fields) +
                      " fields on this device");
  }
  const long slices = (n + kSliceRows - 1) / kSliceRows;
  const long max_halo = sliced_->host.max_halo();
  auto step_blocks = [&](int per_block) { return slices * ((fields + per_block - 1) / per_block); };
  auto halo_bytes = [&](int per_block) { return max_halo * per_block * static_cast<long>(sizeof(float)); };
  const bool per_step = dense_fields_ == 0 && plan_.cluster == 0;
  gather_ = kernel_ == StepPath::Gather;
  if (kernel_ == StepPath::Automatic && per_step) {
    const int staged = fields_per_block(fields, max_halo);
    const StepOccupancy staged_occupancy = step_occupancy(StepShape{staged, 1, operator_streamed_}, halo_bytes(staged));
    gather_ = prefer_gather(staged, step_blocks(staged), staged_occupancy, multiprocessors_);
  }
  fields_per_block_ = dense_fields_ > 0   ? dense_fields_
                      : plan_.cluster > 0 ? plan_.fields
                                          : fields_per_block(fields, gather_ ? 0 : max_halo);
  row_split_ = 1;
  if (dense_fields_ > 0) {
    plan_description_ = "one kernel per step, dense tiles on the tensor cores (3×TF32), " + std::to_string(dense_fields_) +
                        " fields per block";
  } else if (plan_.cluster > 0) {
    plan_description_ = "resident: clusters of " + std::to_string(plan_.cluster) + " blocks × " + std::to_string(plan_.rows) +
                        " rows, " + std::to_string(plan_.fields) + " fields, " + std::to_string(plan_.split) + " threads per row";
  } else if (gather_) {
    plan_description_ = "one kernel per step, halo through L1, " + std::to_string(fields_per_block_) + " fields per block";
  } else {
    const double groups = static_cast<double>(sliced_->host.padded_entries()) / static_cast<double>(n) / kSliceEntryGroup;
    row_split_ = choose_row_split(fields_per_block_, step_blocks(fields_per_block_), groups, multiprocessors_, [&](int split) {
      return step_occupancy(StepShape{fields_per_block_, split, operator_streamed_}, halo_bytes(fields_per_block_));
    });
    plan_description_ = "one kernel per step, " + std::to_string(fields_per_block_) + " fields per block, " +
                        std::to_string(row_split_) + " threads per row";
    if (operator_streamed_) plan_description_ += ", operator streamed";
  }
  const long padded = (fields + fields_per_block_ - 1) / fields_per_block_ * fields_per_block_;
  const long total = n * padded;
  const long leads = problem_.leads();
  const long steps = problem_.steps(), per_sample = problem_.steps_per_sample();
  const long samples = steps / per_sample + 1;
  const long ecg_values = fields * samples * leads;
  // The run's arrays outlive it, so that a simulator run many times (an optimiser's batches)
  // allocates once; host transfers go through one page-locked buffer (docs/performance.md: at
  // 1.2 k × 1 024, fresh pageable arrays cost 29 ms a run).
  for (DeviceBuffer<float>* buffer : {&run_.theta, &run_.u_even, &run_.u_odd, &run_.v, &run_.activation, &run_.repolarisation}) {
    grow_to(*buffer, static_cast<size_t>(total));
  }
  grow_to(run_.ecg, static_cast<size_t>(std::max<long>(1, ecg_values)));
  grow_to(run_.scratch, static_cast<size_t>(std::max<long>(1, fields * leads)));
  const long node_fields = n * fields;
  grow_to(run_.problem_order, static_cast<size_t>(2 * node_fields));
  staging_.grow_to(static_cast<size_t>(ecg_values + 2 * node_fields));
  // θ goes up in the problem's order and into slice order on the device (to_slice_order).
  float* theta = staging_.data();
  std::copy(theta_in.data(), theta_in.data() + node_fields, theta);
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(run_.problem_order.data(), theta, node_fields * sizeof(float), cudaMemcpyHostToDevice,
                                      stream_.get()));
  const int fill_blocks = static_cast<int>(std::min(1024L, (total + 255) / 256));
  to_slice_order<<<fill_blocks, 256, 0, stream_.get()>>>(run_.problem_order.data(), run_.theta.data(), original_node_.data(), n,
                                                         static_cast<int>(fields), static_cast<int>(padded));
  CARDIOBO_CUDA_CHECK_LAUNCH();
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(run_.u_even.data(), 0, total * sizeof(float), stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(run_.v.data(), 0, total * sizeof(float), stream_.get()));
  fill_values<<<fill_blocks, 256, 0, stream_.get()>>>(run_.activation.data(), total, std::numeric_limits<float>::quiet_NaN());
  CARDIOBO_CUDA_CHECK_LAUNCH();
  fill_values<<<fill_blocks, 256, 0, stream_.get()>>>(run_.repolarisation.data(), total, std::numeric_limits<float>::quiet_NaN());
  CARDIOBO_CUDA_CHECK_LAUNCH();
  phases.mark("state upload");
  const auto& p = problem_.model;
  constants_ = ModelConstants{static_cast<float>(p.k), static_cast<float>(p.epsilon0), static_cast<float>(p.mu1),
                              static_cast<float>(p.mu2), static_cast<float>(p.epsilon_constant), p.constant_epsilon ? 1 : 0};
  float* const u_even = run_.u_even.data();
  float* const u_odd = run_.u_odd.data();
  float* const scratch = run_.scratch.data();
  float* const ecg = run_.ecg.data();
  const StateView state{u_even, u_odd, run_.v.data(), run_.theta.data(), run_.activation.data(), run_.repolarisation.data(),
                        stimulus_first_.data(), stimulus_last_.data(), amplitude_.data(), static_cast<int>(padded)};

  SimulationResult result;
  result.fields = fields;
  result.nodes = n;
  result.leads = leads;
  const long per_snapshot =
      problem_.snapshot_interval > 0.0 ? std::max(1L, std::lround(problem_.snapshot_interval / problem_.dt)) : 0;
  for (long s = 0; s < samples; ++s) result.sample_times.push_back(s * per_sample * problem_.dt);
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(step_counter_.data(), 0, sizeof(long), stream_.get()));
  record_sample(u_even, fields, padded, scratch, ecg, samples, 0);

  // A graph covers one sampling period, two when the period is odd so that every replay starts
  // from the even buffer. Snapshots are taken between replays, so they need to fall on them.
  const long graph_steps = per_sample % 2 == 0 ? per_sample : 2 * per_sample;
  const bool use_graph = per_snapshot == 0 || per_snapshot % graph_steps == 0;
  const long replays = use_graph ? steps / graph_steps : 0;
  // Node-fields go back in the problem's node order, N × B, without the padding fields.
  auto to_problem_order_at = [&](const float* sliced, float* original) {
    to_problem_order<<<fill_blocks, 256, 0, stream_.get()>>>(sliced, original, original_node_.data(), n, static_cast<int>(fields),
                                                             static_cast<int>(padded));
    CARDIOBO_CUDA_CHECK_LAUNCH();
  };
  auto take_snapshot = [&](long step) {
    result.snapshot_times.push_back(step * problem_.dt);
    to_problem_order_at((step & 1) ? u_odd : u_even, run_.problem_order.data());
    CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(staging_.data(), run_.problem_order.data(), node_fields * sizeof(float),
                                        cudaMemcpyDeviceToHost, stream_.get()));
    CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
    result.snapshots.insert(result.snapshots.end(), staging_.data(), staging_.data() + node_fields);
  };
  if (per_snapshot > 0) take_snapshot(0);
  phases.mark("first sample");
  Progress progress("simulating " + std::to_string(fields) + " field(s) on the GPU", steps, "steps");
  if (replays > 0) {
    CARDIOBO_CUDA_CHECK(cudaStreamBeginCapture(stream_.get(), cudaStreamCaptureModeThreadLocal));
    for (long local = 0; local < graph_steps; local += per_sample) {
      advance(state, local, per_sample);
      record_sample(((local + per_sample) & 1) ? u_odd : u_even, fields, padded, scratch, ecg, samples, local + per_sample);
    }
    advance_counter<<<1, 1, 0, stream_.get()>>>(step_counter_.data(), static_cast<int>(graph_steps));
    CARDIOBO_CUDA_CHECK_LAUNCH();
    const CudaGraphExec graph = CudaGraphExec::end_capture(stream_.get());
    phases.mark("graph capture");
    for (long replay = 0; replay < replays; ++replay) {
      graph.launch(stream_.get());
      const long done = (replay + 1) * graph_steps;
      if (per_snapshot > 0 && done % per_snapshot == 0) take_snapshot(done);
      progress.advance(graph_steps);
    }
  }
  // The steps no whole replay covers (all of them when snapshots do not fall between replays) run
  // by direct launches up to the next sample or snapshot; the counter holds the steps the replays did.
  const long first = replays * graph_steps;
  for (long step = first; step < steps;) {
    long next = std::min(steps, (step / per_sample + 1) * per_sample);
    if (per_snapshot > 0) next = std::min(next, (step / per_snapshot + 1) * per_snapshot);
    advance(state, step - first, next - step);
    if (next % per_sample == 0) {
      record_sample((next & 1) ? u_odd : u_even, fields, padded, scratch, ecg, samples, next - first);
    }
    if (per_snapshot > 0 && next % per_snapshot == 0) take_snapshot(next);
    progress.advance(next - step);
    step = next;
  }
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  phases.mark(std::to_string(steps) + " steps");
  progress.finish();

  // A blow-up is found on the device, so that a run copies back only what it returns: the earliest
  // non-finite ECG sample (and its first field), then — for what no sample saw — the final state's
  // first non-finite node-field in the problem's order.
  CARDIOBO_CUDA_CHECK(cudaMemsetAsync(run_.first_bad.data(), 0xff, 2 * sizeof(unsigned long long), stream_.get()));
  const float* final_u = (steps & 1) ? u_odd : u_even;
  find_non_finite<<<fill_blocks, 256, 0, stream_.get()>>>(ecg, ecg_values, static_cast<int>(leads), samples, final_u, n,
                                                          static_cast<int>(padded), static_cast<int>(fields),
                                                          original_node_.data(), run_.first_bad.data());
  CARDIOBO_CUDA_CHECK_LAUNCH();
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(first_bad_.data(), run_.first_bad.data(), 2 * sizeof(unsigned long long),
                                      cudaMemcpyDeviceToHost, stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  const unsigned long long* first_bad = first_bad_.data();
  if (first_bad[0] != kNoFailure) {
    const long s = static_cast<long>(first_bad[0]) / fields, b = static_cast<long>(first_bad[0]) % fields;
    throw InputError("simulate: the state became non-finite by step " + std::to_string(s * per_sample) +
                     " (t = " + std::to_string(s * per_sample * problem_.dt * p.ms_per_unit) + " ms), field " +
                     std::to_string(b) + "; reduce the time step");
  }
  if (first_bad[1] != kNoFailure) {
    const long k = static_cast<long>(first_bad[1]);
    throw InputError("simulate: the state became non-finite at node " + std::to_string(k / fields) + ", field " +
                     std::to_string(k % fields) + "; reduce the time step");
  }
  phases.mark("finiteness check");

  // The ECG is already in the CPU backend's layout, B × T × L (store_sample).
  float* const staged_ecg = staging_.data();
  float* const staged_activation = staged_ecg + ecg_values;
  float* const staged_repolarisation = staged_activation + node_fields;
  to_problem_order_at(run_.activation.data(), run_.problem_order.data());
  to_problem_order_at(run_.repolarisation.data(), run_.problem_order.data() + node_fields);
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(staged_ecg, ecg, ecg_values * sizeof(float), cudaMemcpyDeviceToHost, stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(staged_activation, run_.problem_order.data(), 2 * node_fields * sizeof(float),
                                      cudaMemcpyDeviceToHost, stream_.get()));
  CARDIOBO_CUDA_CHECK(cudaStreamSynchronize(stream_.get()));
  result.ecg.assign(staged_ecg, staged_ecg + ecg_values);
  result.activation.assign(staged_activation, staged_activation + node_fields);
  result.repolarisation.assign(staged_repolarisation, staged_repolarisation + node_fields);
  phases.mark("read-back");
  phases.log("cuda simulate " + std::to_string(n) + " nodes × " + std::to_string(fields) + " fields (" + plan_description_ + ")");
  return result;
}

__global__ void fma_peak_kernel(float* out, int iterations) {
  // Eight independent chains per thread keep every FMA pipe busy; the result is stored so the
  // compiler cannot drop the work.
  float a[8];
#pragma unroll
  for (int j = 0; j < 8; ++j) a[j] = threadIdx.x * 1e-7f + j;
  for (int i = 0; i < iterations; ++i) {
#pragma unroll
    for (int j = 0; j < 8; ++j) a[j] = fmaf(a[j], 0.999999f, 1e-7f);
  }
  float sum = 0.0f;
#pragma unroll
  for (int j = 0; j < 8; ++j) sum += a[j];
  out[blockIdx.x * blockDim.x + threadIdx.x] = sum;
}

}  // namespace

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision,
                                                           int ordinal, StepPath kernel) {
  if (precision != Precision::Float32) throw DeviceError("--device cuda: the CUDA simulator computes in float32");
  return std::make_unique<CudaEnsembleSimulator>(problem, ordinal, kernel);
}

DevicePeaks measure_device_peaks(int ordinal) {
  CARDIOBO_CUDA_CHECK(cudaSetDevice(ordinal));
  DevicePeaks peaks;
  CudaEvent start, stop;
  {
    const size_t bytes = size_t(1) << 30;
    DeviceBuffer<unsigned char> from(bytes), to(bytes);
    CARDIOBO_CUDA_CHECK(cudaMemcpy(to.data(), from.data(), bytes, cudaMemcpyDeviceToDevice));  // warm-up
    constexpr int repeats = 10;
    CARDIOBO_CUDA_CHECK(cudaEventRecord(start.get()));
    for (int r = 0; r < repeats; ++r) CARDIOBO_CUDA_CHECK(cudaMemcpyAsync(to.data(), from.data(), bytes, cudaMemcpyDeviceToDevice));
    CARDIOBO_CUDA_CHECK(cudaEventRecord(stop.get()));
    peaks.bandwidth = 2.0 * repeats * static_cast<double>(bytes) / (1e-3 * stop.since(start));
  }
  {
    int sms = 0;
    CARDIOBO_CUDA_CHECK(cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, ordinal));
    const int blocks = sms * 8, threads = 256, iterations = 1 << 16;
    DeviceBuffer<float> out(static_cast<size_t>(blocks) * threads);
    fma_peak_kernel<<<blocks, threads>>>(out.data(), 16);
    CARDIOBO_CUDA_CHECK_LAUNCH();
    CARDIOBO_CUDA_CHECK(cudaEventRecord(start.get()));
    fma_peak_kernel<<<blocks, threads>>>(out.data(), iterations);
    CARDIOBO_CUDA_CHECK_LAUNCH();
    CARDIOBO_CUDA_CHECK(cudaEventRecord(stop.get()));
    peaks.flops = 2.0 * 8.0 * iterations * static_cast<double>(blocks) * threads / (1e-3 * stop.since(start));
  }
  return peaks;
}

}  // namespace cardiobo::cuda
