#pragma once
// CUDA device facts the kernels' plans need beyond the seam's entry points (backend/seam.hpp).

namespace cardiobo::cuda {

/// Compute capability as 10·major + minor, e.g. 90 for an H100.
int compute_capability(int ordinal);

/// The compute capability thread-block clusters (the simulator's resident plans) need.
constexpr int kClusterComputeCapability = 90;

}  // namespace cardiobo::cuda
