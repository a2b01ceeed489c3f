#include "cardiobo/backend/seam.hpp"
#include "cuda/cuda_check.hpp"
#include "cuda/device_query.hpp"

namespace cardiobo::cuda {

int device_count() {
  int count = 0;
  // No driver or no device is an answer here (0), not an error: `--device auto` then takes the CPU.
  if (cudaGetDeviceCount(&count) != cudaSuccess) {
    cudaGetLastError();
    return 0;
  }
  return count;
}

std::string device_name(int ordinal) {
  cudaDeviceProp properties{};
  CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal));
  return properties.name;
}

int compute_capability(int ordinal) {
  cudaDeviceProp properties{};
  CARDIOBO_CUDA_CHECK(cudaGetDeviceProperties(&properties, ordinal));
  return 10 * properties.major + properties.minor;
}

BackendCapabilities capabilities(int ordinal) {
  BackendCapabilities can;
  // The kernels and the VAE's GEMMs compute in float32 only (docs/simulation.md, docs/vae.md).
  can.simulator_precisions = {Precision::Float32};
  can.vae_precisions = {Precision::Float32};
  can.step_paths = {StepPath::Automatic, StepPath::PerStep, StepPath::DenseTiles, StepPath::Gather};
  if (compute_capability(ordinal) >= kClusterComputeCapability) can.step_paths.push_back(StepPath::Resident);
  can.measures_peaks = true;
  return can;
}

}  // namespace cardiobo::cuda
