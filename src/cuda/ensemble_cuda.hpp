#pragma once
// The CUDA ensemble simulator behind cardiobo::make_ensemble_simulator (CUDA builds only).

#include <memory>

#include "cardiobo/backend.hpp"

namespace cardiobo::cuda {

/// How the simulator advances the state (docs/simulation.md): one kernel per step, or a resident
/// plan (a thread-block cluster keeps a sampling period's state on chip; DeviceError when none
/// fits), or one kernel per step with the operator as dense tiles on the tensor cores (3×TF32).
/// `Automatic` takes the one of shorter modelled step: resident for few fields of a small heart,
/// per-step otherwise.
enum class StepKernel { Automatic, PerStep, Resident, DenseTiles };

/// The simulator on device @p ordinal; DeviceError for float64 (the GPU path computes in float32)
/// and, when @p kernel is `Resident`, for a run no resident plan fits.
std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision,
                                                           int ordinal, StepKernel kernel = StepKernel::Automatic);

/// Device-to-device copy bandwidth and float32 FMA peak of device @p ordinal, measured.
DevicePeaks measure_device_peaks(int ordinal);

}  // namespace cardiobo::cuda
