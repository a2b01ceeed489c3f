#pragma once
/// @file forward/aliev_panfilov_math.hpp
/// @brief The Aliev–Panfilov reaction (Aliev & Panfilov 1996, Chaos Solitons Fractals 7:293), the
///        time step of one node (node_step: forward Euler, or the reaction in sub-steps) and the
///        activation/repolarisation record, written once for every backend: header-only, no
///        Eigen, templated on the scalar and __host__ __device__ under nvcc, so that the CPU
///        simulator (float and double) and the CUDA kernels apply exactly these formulas in this
///        order of operations. The model and its units:
///        docs/simulation.md; the parameters: cardiobo/aliev_panfilov.hpp.

#include <math.h>

#include "cardiobo/support/host_device.hpp"

namespace cardiobo::aliev_panfilov_math {

/// @brief The model constants in the scalar of the computation, cast once from
///        AlievPanfilovParameters (reaction_constants in aliev_panfilov.hpp), and the time
///        integrator's reaction sub-steps. Plain data, so a CUDA kernel takes it by value.
template <class T>
struct ReactionConstants {
  T k, epsilon0, mu1, mu2, epsilon_constant;
  int constant_epsilon;  ///< non-zero: ε = epsilon_constant (the seed authors' variant), else ε(u, v)
  int reaction_substeps;  ///< 1: forward Euler of the whole system; M > 1: node_step's splitting
};

/// @brief The reaction of one cell, without diffusion, for excitability θ and an applied current
///        I (Aliev & Panfilov 1996, dimensionless):
///          du/dt = −k u (u − θ)(u − 1) − u v + I
///          dv/dt = ε(u, v) (−v − k u (u − θ − 1)),   ε(u, v) = ε0 + μ1 v / (u + μ2).
template <class T>
CARDIOBO_HOST_DEVICE inline void reaction_rates(T u, T v, T theta, T current, const ReactionConstants<T>& c, T& du,
                                                T& dv) {
  du = -c.k * u * (u - theta) * (u - T(1)) - u * v + current;
  const T epsilon = c.constant_epsilon ? c.epsilon_constant : c.epsilon0 + c.mu1 * v / (u + c.mu2);
  dv = epsilon * (-v - c.k * u * (u - theta - T(1)));
}

/// @brief One step of a node whose diffusion term (A u at the node, from the state at the step's
///        start) is @p diffusion; returns u at the step's end and advances @p v.
///        With one reaction sub-step: forward Euler of the whole system, u + dt (diffusion + du/dt),
///        v + dt dv/dt. With M > 1: a multirate step — the diffusion term held at its value from
///        the step's start while the reaction takes M forward-Euler sub-steps of dt/M
///        (w ← w + (dt/M)(diffusion + du/dt(w, v))). The diffusion step can then sit near its
///        stability limit while the stiff upstroke keeps the small step its accuracy needs; the
///        one sparse product per step is what costs. The diffusion term is held rather than applied
///        at once (Godunov splitting) so that the reaction sees the inflow of current spread over
///        the step, as it arrives at an upstroke, not as a jump of u.
template <class T>
CARDIOBO_HOST_DEVICE inline T node_step(T u, T& v, T theta, T current, T diffusion, const ReactionConstants<T>& c,
                                        T dt) {
  T du, dv;
  if (c.reaction_substeps <= 1) {
    reaction_rates(u, v, theta, current, c, du, dv);
    v = v + dt * dv;
    return u + dt * (diffusion + du);
  }
  const T h = dt / T(c.reaction_substeps);
  T w = u;
  for (int s = 0; s < c.reaction_substeps; ++s) {
    reaction_rates(w, v, theta, current, c, du, dv);
    v = v + h * dv;
    w = w + h * (diffusion + du);
  }
  return w;
}

/// @brief Records the first upward crossing of u = 0.5 (activation) and the first downward one
///        after it (repolarisation), linearly interpolated within the step from @p t to t + dt;
///        true when one was recorded. NaN in @p activation / @p repolarisation means "not yet".
template <class T>
CARDIOBO_HOST_DEVICE inline bool track_crossings(T u, T u_next, T t, T dt, T& activation, T& repolarisation) {
  if (u < T(0.5) && u_next >= T(0.5) && isnan(activation)) {
    activation = t + dt * (T(0.5) - u) / (u_next - u);
    return true;
  }
  if (u >= T(0.5) && u_next < T(0.5) && !isnan(activation) && isnan(repolarisation)) {
    repolarisation = t + dt * (u - T(0.5)) / (u - u_next);
    return true;
  }
  return false;
}

}  // namespace cardiobo::aliev_panfilov_math
