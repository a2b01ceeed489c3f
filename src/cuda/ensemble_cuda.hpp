#pragma once
// The CUDA ensemble simulator behind cardiobo::make_ensemble_simulator (CUDA builds only).

#include <memory>

#include "cardiobo/backend.hpp"

namespace cardiobo::cuda {

/// The simulator on device @p ordinal; DeviceError for float64 (the GPU path computes in float32)
/// and, when @p kernel is `Resident`, for a run no resident plan fits (StepPath: cardiobo/backend.hpp).
std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem, Precision precision,
                                                           int ordinal, StepPath kernel = StepPath::Automatic);

/// Device-to-device copy bandwidth and float32 FMA peak of device @p ordinal, measured.
DevicePeaks measure_device_peaks(int ordinal);

}  // namespace cardiobo::cuda
