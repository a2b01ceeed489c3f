// The cluster-resident kernel: a sampling period per launch, the state on chip between steps
// (step_resident.cuh has the launch side).

#include <cooperative_groups.h>
#include <math_constants.h>

#include <string>
#include <type_traits>

#include "cardiobo/support/error.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/step_common.cuh"
#include "cuda/step_resident.cuh"

namespace cardiobo::cuda::detail {

namespace {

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
      const float un = aliev_panfilov_math::node_step(ui[p], vi[p], th[p], current, diffusion[p], m, clock.dt);
      aliev_panfilov_math::track_crossings(ui[p], un, t, clock.dt, act[p], rep[p]);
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

template <int P, int S>
int capacity_of(const ResidentPlan& plan, long padded_fields, long shared_limit) {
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

}  // namespace

int resident_capacity(const ResidentPlan& plan, long padded_fields, long shared_limit) {
  return with_resident_kernel(plan, [&](auto p, auto sp) { return capacity_of<p(), sp()>(plan, padded_fields, shared_limit); });
}

void launch_resident(const ResidentPlan& plan, const OperatorView& op, const StateView& s, const Clock& clock,
                     const ModelConstants& m, int steps, cudaStream_t stream) {
  with_resident_kernel(plan, [&](auto p, auto sp) {
    cudaLaunchAttribute attribute{};
    const cudaLaunchConfig_t config = resident_config(plan, s.padded_fields, stream, &attribute);
    CARDIOBO_CUDA_CHECK(cudaLaunchKernelEx(&config, resident_euler_period<p(), sp()>, op, s, clock, m, plan.rows, steps));
  });
}

}  // namespace cardiobo::cuda::detail
