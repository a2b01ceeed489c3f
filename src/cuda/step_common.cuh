#pragma once
// The device building blocks the CUDA simulator's step kernels share: vector loads of P fields,
// staging a slice's halo in shared memory, a SELL row's product with the halo state, and the
// Euler update of node-fields with the activation/repolarisation record
// (cardiobo/aliev_panfilov_math.hpp, the CPU backend's formulas).

#include <cstdint>

#include "cardiobo/forward/aliev_panfilov_math.hpp"
#include "cuda/ensemble_views.cuh"

namespace cardiobo::cuda::detail {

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

/// The time step (aliev_panfilov_math.hpp, node_step) of P consecutive node-fields of @p row at @p index, given their diffusion terms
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
    un[p] = aliev_panfilov_math::node_step(ui[p], vi[p], th[p], current, diffusion[p], m, dt);
    crossed |= aliev_panfilov_math::track_crossings(ui[p], un[p], t, dt, act[p], rep[p]);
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
/// current two are summed, so that an iteration does not issue its loads and then wait out their
/// L2 latency before its first multiply-add. Where the staged kernel's operator is @p Streamed
/// from DRAM each step (larger than L2), the unrolled loop, which issues four groups' loads before
/// their sums, is faster: DRAM's latency takes more bytes in flight than two groups ahead hold.
/// The L1 gather is faster pipelined, so it stays so (docs/performance.md, "Operator loads", has
/// the measured figures).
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

}  // namespace cardiobo::cuda::detail
