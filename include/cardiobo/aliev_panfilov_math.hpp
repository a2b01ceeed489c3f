#pragma once
/// @file aliev_panfilov_math.hpp
/// @brief The Aliev–Panfilov reaction (Aliev & Panfilov 1996, Chaos Solitons Fractals 7:293), the
///        forward-Euler step of one node and the activation/repolarisation record, written once
///        for every backend: header-only, no Eigen, templated on the scalar and __host__ __device__
///        under nvcc, so that the CPU simulator (float and double) and the CUDA kernels apply
///        exactly these formulas in this order of operations. The model and its units:
///        docs/simulation.md; the parameters: cardiobo/aliev_panfilov.hpp.

#include <math.h>

#include "cardiobo/host_device.hpp"

namespace cardiobo::aliev_panfilov_math {

/// @brief The model constants in the scalar of the computation, cast once from
///        AlievPanfilovParameters (reaction_constants in aliev_panfilov.hpp). Plain data, so a
///        CUDA kernel takes it by value.
template <class T>
struct ReactionConstants {
  T k, epsilon0, mu1, mu2, epsilon_constant;
  int constant_epsilon;  ///< non-zero: ε = epsilon_constant (the seed authors' variant), else ε(u, v)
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

/// @brief One forward-Euler step of a node whose diffusion term (A u at the node) is
///        @p diffusion: returns u + dt (diffusion + du/dt) and advances @p v by dt · dv/dt.
template <class T>
CARDIOBO_HOST_DEVICE inline T euler_step(T u, T& v, T theta, T current, T diffusion, const ReactionConstants<T>& c,
                                         T dt) {
  T du, dv;
  reaction_rates(u, v, theta, current, c, du, dv);
  v = v + dt * dv;
  return u + dt * (diffusion + du);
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
