#pragma once
// The cluster-resident kernel (resident_euler_period, step_resident.cu): a whole sampling period
// in one launch on a thread-block cluster that keeps the state in shared memory (Hopper, compute
// capability 9.0). Its plan, its capacity on the device and its launch.

#include <cuda_runtime.h>

#include "cuda/ensemble_views.cuh"

namespace cardiobo::cuda::detail {

/// Threads a block of the resident kernel may have.
constexpr int kMaxResidentThreads = 1024;

/// Register budget: P = 4 needs ~100 registers a thread, so at most 512 threads a block.
constexpr int resident_thread_limit(int fields) { return fields == 4 ? 512 : kMaxResidentThreads; }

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

/// Clusters of @p plan that the device runs at once (0: the plan cannot be launched), after
/// allowing the kernel @p shared_limit bytes of shared memory per block and, for C > 8, a
/// non-portable cluster size (attributes of the kernel, so the same for every plan).
int resident_capacity(const ResidentPlan& plan, long padded_fields, long shared_limit);

/// Steps [clock's step, + @p steps) of @p plan in one launch on @p stream.
void launch_resident(const ResidentPlan& plan, const OperatorView& op, const StateView& s, const Clock& clock,
                     const ModelConstants& m, int steps, cudaStream_t stream);

}  // namespace cardiobo::cuda::detail
