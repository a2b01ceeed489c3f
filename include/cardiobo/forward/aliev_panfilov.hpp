#pragma once
/// @file forward/aliev_panfilov.hpp
/// @brief The Aliev–Panfilov two-variable model (Aliev & Panfilov 1996, Chaos Solitons Fractals
///        7:293; docs/simulation.md) in its dimensionless form:
///          du/dt = ∇·(D∇u) − k u (u − θ)(u − 1) − u v + I_stim
///          dv/dt = ε(u, v) (−v − k u (u − θ − 1)),   ε(u, v) = ε0 + μ1 v / (u + μ2)
///        with t_ms = 12.9 t and V_mV = 100 u − 80 at the interface. The reaction's arithmetic,
///        shared with the CUDA kernels, is in aliev_panfilov_math.hpp.

#include <cmath>
#include <vector>

#include "cardiobo/forward/aliev_panfilov_math.hpp"

namespace cardiobo {

/// @brief Model constants (defaults: Aliev & Panfilov 1996).
struct AlievPanfilovParameters {
  double k = 8.0;
  double epsilon0 = 0.002;
  double mu1 = 0.2;
  double mu2 = 0.3;
  bool constant_epsilon = false;  ///< the `epsilon: constant` variant of the seed authors' code
  double epsilon_constant = 0.01;
  /// @brief Milliseconds per dimensionless time unit: 12.9 for the 1996 parameters. The constant-ε
  ///        variant repolarises about ten times faster in the same units; its users set the scale
  ///        that matches their action potential duration (docs/simulation.md).
  double ms_per_unit = 12.9;
};

/// @brief The constants of @p p in the scalar T of a computation, with @p reaction_substeps of
///        the time integrator (aliev_panfilov_math.hpp, node_step).
template <class T>
inline aliev_panfilov_math::ReactionConstants<T> reaction_constants(const AlievPanfilovParameters& p,
                                                                    long reaction_substeps = 1) {
  return {static_cast<T>(p.k),   static_cast<T>(p.epsilon0),         static_cast<T>(p.mu1),
          static_cast<T>(p.mu2), static_cast<T>(p.epsilon_constant), p.constant_epsilon ? 1 : 0,
          static_cast<int>(reaction_substeps)};
}

/// @brief Reaction terms of one cell: (du/dt, dv/dt) without diffusion, for excitability θ and an
///        applied current (aliev_panfilov_math::reaction_rates, which every backend uses).
template <class T>
inline void aliev_panfilov_rates(T u, T v, T theta, T current, const AlievPanfilovParameters& p, T& du, T& dv) {
  aliev_panfilov_math::reaction_rates(u, v, theta, current, reaction_constants<T>(p), du, dv);
}

/// @brief Time integration of the cells.
enum class Integrator { ForwardEuler, Heun, RungeKutta4 };

/// @brief A single-cell run: u and v every @p record_every steps.
struct CellTrace {
  std::vector<double> time;  ///< dimensionless
  std::vector<double> u, v;
};

/// @brief A rectangular current pulse.
struct Pulse {
  double onset = 0.0;      ///< dimensionless time
  double duration = 0.2;
  double amplitude = 2.0;  ///< in du/dt units
};

/// @brief Integrates one cell from rest (u = v = 0) to @p end with step @p dt.
CellTrace simulate_cell(const AlievPanfilovParameters& parameters, double theta, const Pulse& pulse, double dt,
                        double end, Integrator integrator, long record_every = 1);

/// @brief Features of one action potential.
struct ActionPotential {
  double upstroke = NAN;      ///< first time u crosses 0.5 upwards (interpolated)
  double peak = NAN;          ///< maximum of u
  double upstroke_velocity = NAN;  ///< maximum du/dt on the upstroke (the classic (dV/dt)max biomarker)
  double repolarised = NAN;   ///< first time after the upstroke u crosses 0.5 downwards
  double duration() const { return repolarised - upstroke; }
};

/// @brief Upstroke, peak and repolarisation of a trace (NaN entries when absent).
ActionPotential action_potential_features(const CellTrace& trace);

}  // namespace cardiobo
