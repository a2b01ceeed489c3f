#pragma once
/// @file forward/calibration.hpp
/// @brief Conduction velocity of the discretised model, measured on a slab, and the calibration
///        of the diffusion coefficients to target velocities (docs/simulation.md: ≈ 0.6 m/s along
///        fibres). On hearts of a few thousand nodes h is larger than the depolarisation front
///        (~2 mm), and the discrete front runs slower than the continuum one; calibrating D at the
///        heart's own spacing restores the physiological activation sequence.

#include "cardiobo/forward/forward_config.hpp"
#include "cardiobo/support/device.hpp"

namespace cardiobo {

/// @brief A slab of tissue: a jittered lattice in [0, L] × [0, W] × [0, W] mm, fibres along x
///        (longitudinal propagation) or along y (transverse), stimulated on the face layer
///        x < max(1.5 h, 3 mm).
struct SlabSpec {
  double spacing_mm = 1.0;
  double length_mm = 40.0;
  double width_mm = 10.0;
  double jitter = 0.15;
  bool fibres_along_x = true;
  std::uint64_t seed = 1;
};

/// @brief One measurement.
struct SlabMeasurement {
  double velocity_m_per_s = 0.0;  ///< 0 when the wave did not cross the measuring window
  long nodes = 0;
  double dt_ms = 0.0;
  double nonzeros_per_row = 0.0;
};

/// @brief Conduction velocity along x: 1 / slope of a least-squares line of activation time
///        against x over the nodes of the middle third (in length) and middle half (across).
///        Uses @p config's meshfree, model, time and stimulus settings and its diffusion
///        coefficients; time.dt_ms when set, else the automatic step. Simulates on @p device in
///        its best precision (best_simulator_precision: float64 on the CPU), since a front's
///        timing over a few millimetres is what is measured.
SlabMeasurement measure_slab_velocity(const SlabSpec& slab, const ForwardConfig& config, const Device& device);

/// @brief Diffusion coefficients for which slabs of spacing @p spacing_mm conduct at the targets
///        (longitudinal with fibres along x, transverse with fibres across), to 1%; InputError when
///        20 iterations do not get there.
ConductivityConfig calibrate_diffusion(double spacing_mm, const ForwardConfig& config, double target_longitudinal_m_per_s,
                                       double target_transverse_m_per_s, const Device& device);

}  // namespace cardiobo
