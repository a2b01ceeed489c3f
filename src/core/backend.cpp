#include "cardiobo/backend.hpp"

#include <cmath>

#include "cardiobo/error.hpp"

#ifdef CARDIOBO_HAVE_CUDA
#include "cuda/ensemble_cuda.hpp"
#endif

namespace cardiobo {

long SimulationProblem::steps() const { return std::lround(duration / dt); }

long SimulationProblem::steps_per_sample() const { return std::max(1L, std::lround(sample_interval / dt)); }

void validate_theta(const MatrixRM& theta, long nodes, const std::string& source) {
  if (theta.rows() != nodes) {
    throw InputError(source + ": θ has " + std::to_string(theta.rows()) + " values per field, the heart has " +
                     std::to_string(nodes) + " nodes");
  }
  if (theta.cols() < 1) throw InputError(source + ": no θ field given");
  for (long i = 0; i < theta.rows(); ++i) {
    for (long b = 0; b < theta.cols(); ++b) {
      const double value = theta(i, b);
      if (!std::isfinite(value)) {
        throw InputError(source + ": θ of field " + std::to_string(b) + " at node " + std::to_string(i) + " is not finite");
      }
      if (value < 0.0 || value > 1.0) {
        throw InputError(source + ": θ of field " + std::to_string(b) + " at node " + std::to_string(i) + " = " +
                         std::to_string(value) + " is outside [0, 1]");
      }
    }
  }
}

StepPath parse_step_path(const std::string& text, const std::string& flag) {
  if (text == "auto") return StepPath::Automatic;
  if (text == "per-step") return StepPath::PerStep;
  if (text == "resident") return StepPath::Resident;
  if (text == "dense-tiles") return StepPath::DenseTiles;
  if (text == "gather") return StepPath::Gather;
  throw InputError(flag + " " + text + ": expected auto, per-step, resident, dense-tiles or gather");
}

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const Device& device, const SimulationProblem& problem,
                                                           Precision precision, StepPath path) {
  if (device.kind == DeviceKind::Cuda) {
#ifdef CARDIOBO_HAVE_CUDA
    // float64 stays on the CPU under --device auto; asked for explicitly on a GPU it is an error.
    if (precision == Precision::Float32 || !device.automatic) {
      return cuda::make_ensemble_simulator(problem, precision, device.cuda_ordinal, path);
    }
#else
    throw DeviceError("--device cuda: this cardiobo was built without CUDA (reconfigure with -DCARDIOBO_CUDA=ON)");
#endif
  }
  if (path != StepPath::Automatic) {
    throw DeviceError("--step-kernel: the CPU backend has one way to step; a kernel can be chosen with --device cuda only");
  }
  return cpu::make_ensemble_simulator(problem, precision);
}

DevicePeaks measure_device_peaks(const Device& device) {
  if (device.kind != DeviceKind::Cuda) throw DeviceError("bench: peaks are measured on CUDA devices only");
#ifdef CARDIOBO_HAVE_CUDA
  return cuda::measure_device_peaks(device.cuda_ordinal);
#else
  throw DeviceError("--device cuda: this cardiobo was built without CUDA (reconfigure with -DCARDIOBO_CUDA=ON)");
#endif
}

}  // namespace cardiobo
