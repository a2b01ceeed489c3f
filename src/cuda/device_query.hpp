#pragma once
// CUDA runtime queries behind cardiobo::resolve_device (compiled only with CARDIOBO_CUDA).

#include <string>

namespace cardiobo::cuda {

/// Number of CUDA devices; 0 when there is no driver or no device (never throws).
int device_count();

/// The device's marketing name, e.g. "NVIDIA H100 80GB HBM3".
std::string device_name(int ordinal);

/// Compute capability as 10·major + minor, e.g. 90 for an H100.
int compute_capability(int ordinal);

/// The compute capability thread-block clusters (the simulator's resident plans) need.
constexpr int kClusterComputeCapability = 90;

}  // namespace cardiobo::cuda
