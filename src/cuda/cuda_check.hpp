#pragma once
// CARDIOBO_CUDA_CHECK: every CUDA runtime call and every kernel launch is checked, and a failure
// throws with the call's text, file, line, error name and message (cuCollections' CUCO_TRY style).
// CARDIOBO_CUBLAS_CHECK does the same for cuBLAS calls, with the cuBLAS status.

#include <cublas_v2.h>
#include <cuda_runtime.h>

#include <string>

#include "cardiobo/support/error.hpp"

namespace cardiobo::cuda {

/// Throws the DeviceError of a failed call: the library, the status name and message, the call's
/// text, file and line. Success is cudaSuccess and CUBLAS_STATUS_SUCCESS, both 0.
inline void check_status(cudaError_t status, const char* call, const char* file, int line) {
  if (status == cudaSuccess) return;
  throw DeviceError(std::string("CUDA error ") + cudaGetErrorName(status) + " (" + cudaGetErrorString(status) +
                    ") in " + call + " at " + file + ":" + std::to_string(line));
}

inline void check_status(cublasStatus_t status, const char* call, const char* file, int line) {
  if (status == CUBLAS_STATUS_SUCCESS) return;
  throw DeviceError(std::string("cuBLAS error ") + cublasGetStatusName(status) + " (" + cublasGetStatusString(status) +
                    ") in " + call + " at " + file + ":" + std::to_string(line));
}

}  // namespace cardiobo::cuda

/// A CUDA runtime call; the status type picks the message.
#define CARDIOBO_CUDA_CHECK(call) ::cardiobo::cuda::check_status((call), #call, __FILE__, __LINE__)

/// After a kernel launch: launch-configuration errors now, execution errors at the next sync.
#define CARDIOBO_CUDA_CHECK_LAUNCH() CARDIOBO_CUDA_CHECK(cudaGetLastError())

/// A cuBLAS call.
#define CARDIOBO_CUBLAS_CHECK(call) \
  ::cardiobo::cuda::check_status((call), #call, __FILE__, __LINE__)
