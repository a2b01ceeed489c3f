#include "cardiobo/backend.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "cardiobo/backend_seam.hpp"
#include "cardiobo/error.hpp"

namespace cardiobo {

long SimulationProblem::steps() const { return std::lround(duration / dt); }

long SimulationProblem::steps_per_sample() const { return std::max(1L, std::lround(sample_interval / dt)); }

void SimulationProblem::validate() const {
  const auto n = static_cast<size_t>(nodes());
  if (stimulus.onset.size() != n || stimulus.end.size() != n || stimulus.amplitude.size() != n) {
    throw InputError("simulate: the stimulus schedule does not cover every node");
  }
  if (reaction_substeps < 1 || reaction_substeps > 64) {
    throw InputError("simulate: time.reaction_substeps: " + std::to_string(reaction_substeps) + " is not in [1, 64]");
  }
  if (leads() > 0 && transfer.cols() != nodes()) {
    throw InputError("simulate: the ECG transfer matrix has " + std::to_string(transfer.cols()) + " columns for " +
                     std::to_string(nodes()) + " nodes");
  }
}

int first_step_at_or_after(double time, double dt) {
  if (!(time < std::numeric_limits<int>::max() * dt)) return std::numeric_limits<int>::max();
  long step = std::max(0L, static_cast<long>(std::ceil(time / dt)) - 1);
  while (static_cast<double>(step) * dt < time) ++step;
  while (step > 0 && static_cast<double>(step - 1) * dt >= time) --step;
  return static_cast<int>(step);
}

std::vector<int> first_steps_at_or_after(const std::vector<double>& times, double dt) {
  std::vector<int> steps(times.size());
  for (size_t i = 0; i < times.size(); ++i) steps[i] = first_step_at_or_after(times[i], dt);
  return steps;
}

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

std::string step_path_name(StepPath path) {
  switch (path) {
    case StepPath::Automatic: return "auto";
    case StepPath::PerStep: return "per-step";
    case StepPath::Resident: return "resident";
    case StepPath::DenseTiles: return "dense-tiles";
    case StepPath::Gather: return "gather";
  }
  return "auto";
}

StepPath parse_step_path(const std::string& text, const std::string& flag) {
  for (StepPath path : {StepPath::Automatic, StepPath::PerStep, StepPath::Resident, StepPath::DenseTiles, StepPath::Gather}) {
    if (text == step_path_name(path)) return path;
  }
  throw InputError(flag + " " + text + ": expected auto, per-step, resident, dense-tiles or gather");
}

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
