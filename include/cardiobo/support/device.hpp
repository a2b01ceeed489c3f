#pragma once
/// @file support/device.hpp
/// @brief Where computations run: `--device auto|cpu|cuda`, resolved once at start-up.

#include <string>

#include "cardiobo/support/error.hpp"

namespace cardiobo {

/// @brief A compute backend.
enum class DeviceKind { Cpu, Cuda };

/// @brief The arithmetic a backend computes in (a simulator's state, a VAE's parameters).
enum class Precision { Float32, Float64 };

/// @brief The resolved device: its kind, the CUDA ordinal, and a description for the log.
struct Device {
  DeviceKind kind = DeviceKind::Cpu;
  int cuda_ordinal = -1;
  std::string description;
  bool automatic = false;  ///< chosen by "auto": a backend without this capability may fall back to the CPU
};

/// @brief Number of CUDA devices visible (0 in a build without CUDA or without a driver).
int cuda_device_count();

/// @brief The CPU, as resolve_device("cpu") gives it: for tests and for work that names the CPU.
Device cpu_device();

/// @brief Resolves "auto" (CUDA when built in and a device is present, else CPU), "cpu" or
///        "cuda" (DeviceError "built without CUDA" / "no CUDA device"); a rank uses device
///        local_rank % count, its index among the ranks of its host (Communicator::local_rank),
///        so ranks spread over a host's visible GPUs (and share them when there are more ranks).
///        Anything else is a DeviceError naming the flag. The CLI calls it once per run, before
///        the subcommand starts, and logs the result.
Device resolve_device(const std::string& request, int local_rank = 0);

/// @brief The one error of `--device cuda` in a build without CUDA (src/cuda/not_built.cpp
///        throws it from every CUDA entry point when CUDA is off).
DeviceError cuda_not_built_error();

/// @brief "cpu" or "cuda".
std::string to_string(DeviceKind kind);

}  // namespace cardiobo
