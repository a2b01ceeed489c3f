#pragma once
// The CUDA VAE engine behind cardiobo::make_vae_engine (CUDA builds only).

#include <memory>

#include "cardiobo/vae.hpp"

namespace cardiobo::cuda {

/// The engine on device @p ordinal, float32 (DeviceError for float64 and for an unusable device).
std::unique_ptr<VaeEngine> make_vae_engine(const VaeArchitecture& architecture, Precision precision,
                                           const AdamOptions& adam, int ordinal);

}  // namespace cardiobo::cuda
