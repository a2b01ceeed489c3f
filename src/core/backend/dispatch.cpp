// The backend dispatch: which backend serves a device, what it can do, and the one fallback
// policy of make_ensemble_simulator and make_vae_engine (docs/architecture.md, "The backend seam").

#include "cardiobo/forward/backend.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "cardiobo/backend/seam.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo {

BackendCapabilities capabilities_of(const Device& device) {
  return device.kind == DeviceKind::Cuda ? cuda::capabilities(device.cuda_ordinal) : cpu::capabilities(0);
}

namespace {

std::string precision_name(Precision precision) { return precision == Precision::Float64 ? "float64" : "float32"; }

template <class T>
bool contains(const std::vector<T>& values, T value) {
  return std::find(values.begin(), values.end(), value) != values.end();
}

/// What a factory call asks of a backend, and why the device's backend cannot give it.
struct Request {
  std::string what;  ///< "the simulator", "the VAE", for the messages
  std::optional<Precision> simulator_precision, vae_precision;
  StepPath path = StepPath::Automatic;
  bool peaks = false;
};

std::optional<std::string> refusal(const BackendCapabilities& can, const Request& request) {
  if (request.simulator_precision && !contains(can.simulator_precisions, *request.simulator_precision)) {
    return "the simulator has no " + precision_name(*request.simulator_precision) + " path here";
  }
  if (request.vae_precision && !contains(can.vae_precisions, *request.vae_precision)) {
    return "the VAE engine has no " + precision_name(*request.vae_precision) + " path here";
  }
  if (request.path != StepPath::Automatic && !contains(can.step_paths, request.path)) {
    return "--step-kernel " + step_path_name(request.path) + " is not available here";
  }
  if (request.peaks && !can.measures_peaks) return "peaks are measured on CUDA devices only";
  return std::nullopt;
}

/// The one fallback policy of every backend entry point: the device's own backend when it can
/// serve the request; else, when the device was chosen by `--device auto`, the CPU (logged); else
/// a DeviceError naming the device and what it lacks.
Device serving_device(const Device& device, const Request& request) {
  std::optional<std::string> reason;
  try {
    reason = refusal(capabilities_of(device), request);
  } catch (const DeviceError& e) {
    if (!device.automatic) throw;
    reason = e.what();  // a device that cannot even be queried serves nothing
  }
  if (!reason) return device;
  if (device.kind == DeviceKind::Cuda && device.automatic && !refusal(cpu::capabilities(0), request)) {
    spdlog::info("--device auto: {} runs on the CPU ({} on {})", request.what, *reason, device.description);
    return cpu_device();
  }
  throw DeviceError("--device " + to_string(device.kind) + ": " + *reason);
}

int ordinal(const Device& device) { return device.kind == DeviceKind::Cuda ? device.cuda_ordinal : 0; }

}  // namespace

std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const Device& device, const SimulationProblem& problem,
                                                           Precision precision, StepPath path) {
  problem.validate();
  Request request{"the simulator", precision, std::nullopt, path, false};
  const Device serving = serving_device(device, request);
  return serving.kind == DeviceKind::Cuda ? cuda::make_ensemble_simulator(problem, precision, ordinal(serving), path)
                                          : cpu::make_ensemble_simulator(problem, precision, ordinal(serving), path);
}

std::unique_ptr<VaeEngine> make_vae_engine(const Device& device, const VaeArchitecture& architecture,
                                           Precision precision, const AdamOptions& adam) {
  architecture.validate();
  Request request{"the VAE", std::nullopt, precision, StepPath::Automatic, false};
  const Device serving = serving_device(device, request);
  return serving.kind == DeviceKind::Cuda ? cuda::make_vae_engine(architecture, precision, adam, ordinal(serving))
                                          : cpu::make_vae_engine(architecture, precision, adam, ordinal(serving));
}

DevicePeaks measure_device_peaks(const Device& device) {
  Request request{"the peak measurement", std::nullopt, std::nullopt, StepPath::Automatic, true};
  const Device serving = serving_device(device, request);
  return serving.kind == DeviceKind::Cuda ? cuda::measure_device_peaks(ordinal(serving))
                                          : cpu::measure_device_peaks(ordinal(serving));
}

Precision best_simulator_precision(const Device& device) {
  return contains(capabilities_of(device).simulator_precisions, Precision::Float64) ? Precision::Float64
                                                                                    : Precision::Float32;
}

}  // namespace cardiobo
