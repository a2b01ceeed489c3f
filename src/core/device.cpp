#include "cardiobo/device.hpp"

#include <omp.h>

#include "cardiobo/error.hpp"
#include "cardiobo/version.hpp"

#ifdef CARDIOBO_HAVE_CUDA
#include "cuda/device_query.hpp"
#endif

namespace cardiobo {

int cuda_device_count() {
#ifdef CARDIOBO_HAVE_CUDA
  return cuda::device_count();
#else
  return 0;
#endif
}

std::string to_string(DeviceKind kind) { return kind == DeviceKind::Cuda ? "cuda" : "cpu"; }

Device resolve_device(const std::string& request, int rank) {
  if (request != "auto" && request != "cpu" && request != "cuda") {
    throw DeviceError("--device: unknown device '" + request + "' (expected auto, cpu or cuda)");
  }
  Device device;
  device.automatic = request == "auto";
  if (request == "cuda" || request == "auto") {
    if (!built_with_cuda()) {
      if (request == "cuda") {
        throw DeviceError("--device cuda: this cardiobo was built without CUDA (reconfigure with -DCARDIOBO_CUDA=ON)");
      }
    } else {
      const int count = cuda_device_count();
      if (count == 0 && request == "cuda") throw DeviceError("--device cuda: no CUDA device is visible on this machine");
      if (count > 0) {
        device.kind = DeviceKind::Cuda;
        device.cuda_ordinal = rank % count;
#ifdef CARDIOBO_HAVE_CUDA
        device.description = "cuda:" + std::to_string(device.cuda_ordinal) + " (" +
                             cuda::device_name(device.cuda_ordinal) + ", " + std::to_string(count) + " visible)";
#endif
        return device;
      }
    }
  }
  device.kind = DeviceKind::Cpu;
  device.description = "cpu (" + std::to_string(omp_get_max_threads()) + " OpenMP threads)";
  return device;
}

}  // namespace cardiobo
