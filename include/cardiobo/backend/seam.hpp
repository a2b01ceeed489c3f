#pragma once
/// @file backend/seam.hpp
/// @brief The seam between backend-neutral code and the compute backends, in the layout of
///        Ginkgo: every entry point a backend provides is declared once, below, and the same
///        declarations stand in `cardiobo::cpu` (src/cpu) and `cardiobo::cuda` (src/cuda). A
///        build without CUDA compiles src/cuda/not_built.cpp instead of the kernels, whose entry
///        points throw one DeviceError, so no backend-neutral file carries a preprocessor branch.
///        Only the dispatch in src/core/backend/dispatch.cpp and src/core/backend/device.cpp calls these; the rest
///        of the library and the CLI use make_ensemble_simulator, make_vae_engine,
///        measure_device_peaks and resolve_device, which apply one fallback policy
///        (docs/architecture.md, "The backend seam").

#include <memory>
#include <string>
#include <vector>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo {

/// @brief The entry points of one backend, each taking the device's ordinal within the backend
///        (the CPU is one device, ordinal 0):
///        - device_count: devices visible (0 without a driver; never throws);
///        - device_name: e.g. "NVIDIA H100 80GB HBM3" or "CPU (16 OpenMP threads)";
///        - capabilities: what the device can do (BackendCapabilities);
///        - make_ensemble_simulator: the simulator of @p problem (the caller has checked the
///          precision and path against capabilities);
///        - make_vae_engine: the VAE engine of @p architecture;
///        - measure_device_peaks: measured bandwidth and float32 FMA peak.
#define CARDIOBO_BACKEND_ENTRY_POINTS                                                                        \
  int device_count();                                                                                         \
  std::string device_name(int ordinal);                                                                       \
  BackendCapabilities capabilities(int ordinal);                                                              \
  std::unique_ptr<EnsembleSimulator> make_ensemble_simulator(const SimulationProblem& problem,                \
                                                             Precision precision, int ordinal, StepPath path); \
  std::unique_ptr<VaeEngine> make_vae_engine(const VaeArchitecture& architecture, Precision precision,        \
                                             const AdamOptions& adam, int ordinal);                           \
  DevicePeaks measure_device_peaks(int ordinal);

namespace cpu {
CARDIOBO_BACKEND_ENTRY_POINTS
}  // namespace cpu

namespace cuda {
CARDIOBO_BACKEND_ENTRY_POINTS
}  // namespace cuda

#undef CARDIOBO_BACKEND_ENTRY_POINTS

}  // namespace cardiobo
