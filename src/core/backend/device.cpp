#include "cardiobo/support/device.hpp"

#include "cardiobo/backend/seam.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/support/version.hpp"

namespace cardiobo {

int cuda_device_count() { return cuda::device_count(); }

std::string to_string(DeviceKind kind) { return kind == DeviceKind::Cuda ? "cuda" : "cpu"; }

DeviceError cuda_not_built_error() {
  return DeviceError("--device cuda: this cardiobo was built without CUDA (reconfigure with -DCARDIOBO_CUDA=ON)");
}

Device cpu_device() {
  Device device;
  device.kind = DeviceKind::Cpu;
  device.cuda_ordinal = -1;
  device.description = "cpu (" + cpu::device_name(0) + ")";
  return device;
}

Device resolve_device(const std::string& request, int local_rank) {
  if (request != "auto" && request != "cpu" && request != "cuda") {
    throw DeviceError("--device: unknown device '" + request + "' (expected auto, cpu or cuda)");
  }
  const bool automatic = request == "auto";
  if (request == "cuda" && !built_with_cuda()) throw cuda_not_built_error();
  const int count = request == "cpu" ? 0 : cuda::device_count();
  if (count == 0 && request == "cuda") throw DeviceError("--device cuda: no CUDA device is visible on this machine");
  if (count == 0) {
    Device device = cpu_device();
    device.automatic = automatic;
    return device;
  }
  Device device;
  device.kind = DeviceKind::Cuda;
  device.automatic = automatic;
  device.cuda_ordinal = local_rank % count;
  device.description = "cuda:" + std::to_string(device.cuda_ordinal) + " (" + cuda::device_name(device.cuda_ordinal) +
                       ", " + std::to_string(count) + " visible)";
  return device;
}

}  // namespace cardiobo
