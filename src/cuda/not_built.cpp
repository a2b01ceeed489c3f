// The CUDA entry points of a build without CUDA (CMake compiles this file instead of the kernels
// when CARDIOBO_CUDA is off): no device is visible, and asking for one is the single DeviceError
// of a missing backend, so backend-neutral code needs no preprocessor branch.

#include "cardiobo/backend/seam.hpp"
#include "cardiobo/support/device.hpp"

namespace cardiobo::cuda {

int device_count() { return 0; }

std::string device_name(int) { throw cuda_not_built_error(); }

BackendCapabilities capabilities(int) { throw cuda_not_built_error(); }

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem&, Precision, int, StepPath) {
  throw cuda_not_built_error();
}

std::unique_ptr<VaeEngine> make_vae_engine(const VaeArchitecture&, Precision, const AdamOptions&, int) {
  throw cuda_not_built_error();
}

DevicePeaks measure_device_peaks(int) { throw cuda_not_built_error(); }

}  // namespace cardiobo::cuda
