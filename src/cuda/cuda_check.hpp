#pragma once
// CARDIOBO_CUDA_CHECK: every CUDA runtime call and every kernel launch is checked, and a failure
// throws with the call's text, file, line, error name and message (cuCollections' CUCO_TRY style).

#include <cuda_runtime.h>

#include <string>

#include "cardiobo/error.hpp"

namespace cardiobo::cuda {

[[noreturn]] inline void throw_cuda_error(cudaError_t status, const char* call, const char* file, int line) {
  throw DeviceError(std::string("CUDA error ") + cudaGetErrorName(status) + " (" + cudaGetErrorString(status) +
                    ") in " + call + " at " + file + ":" + std::to_string(line));
}

}  // namespace cardiobo::cuda

#define CARDIOBO_CUDA_CHECK(call)                                                          \
  do {                                                                                     \
    cudaError_t cardiobo_cuda_status_ = (call);                                            \
    if (cardiobo_cuda_status_ != cudaSuccess) {                                            \
      ::cardiobo::cuda::throw_cuda_error(cardiobo_cuda_status_, #call, __FILE__, __LINE__); \
    }                                                                                      \
  } while (0)

/// After a kernel launch: launch-configuration errors now, execution errors at the next sync.
#define CARDIOBO_CUDA_CHECK_LAUNCH() CARDIOBO_CUDA_CHECK(cudaGetLastError())
