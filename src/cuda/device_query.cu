#include "cuda/cuda_check.hpp"
#include "cuda/device_query.hpp"

namespace cardiobo::cuda {

int device_count() {
  int count = 0;
  // No driver or no device is an answer here (0), not an error: the caller falls back to the CPU.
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

}  // namespace cardiobo::cuda
