// The CPU backend's device entry points (backend_seam.hpp): one device, every precision, one way
// to step, and no peak measurement (the CPU benchmarks compare against a reference run instead).

#include <omp.h>

#include "cardiobo/backend_seam.hpp"
#include "cardiobo/error.hpp"

namespace cardiobo::cpu {

int device_count() { return 1; }

std::string device_name(int) { return std::to_string(omp_get_max_threads()) + " OpenMP threads"; }

BackendCapabilities capabilities(int) {
  BackendCapabilities can;
  can.simulator_precisions = {Precision::Float32, Precision::Float64};
  can.vae_precisions = {Precision::Float32, Precision::Float64};
  can.step_paths = {StepPath::Automatic};
  can.measures_peaks = false;
  return can;
}

DevicePeaks measure_device_peaks(int) { throw DeviceError("bench: peaks are measured on CUDA devices only"); }

}  // namespace cardiobo::cpu
