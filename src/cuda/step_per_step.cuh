#pragma once
// The per-step kernel (sliced_euler_step, step_per_step.cu): one time step (node_step) of the
// ensemble per launch, each block staging its slice's halo in shared memory. Its shape, the
// dispatch of a shape to the kernel's template arguments, and its launch.

#include <cuda_runtime.h>

#include <string>
#include <type_traits>

#include "cardiobo/support/error.hpp"
#include "cuda/ensemble_views.cuh"
#include "cuda/step_rules.hpp"

namespace cardiobo::cuda::detail {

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

/// One step of the per-step kernel of @p shape on @p stream, with the halo of @p max_halo nodes
/// staged.
void launch_step(const StepShape& shape, const OperatorView& op, const StateView& s, const Clock& clock,
                 const ModelConstants& m, long max_halo, cudaStream_t stream);

/// Lets every per-step kernel variant use up to kMaxHaloBytes of dynamic shared memory (above the
/// 48 KB default); once per simulator, outside any graph capture.
void allow_large_halos();

/// The occupancy of the per-step kernel of @p shape with @p halo_bytes of shared memory a block.
StepOccupancy step_occupancy(const StepShape& shape, long halo_bytes);

}  // namespace cardiobo::cuda::detail
