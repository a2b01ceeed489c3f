#pragma once
/// @file learning/vae_math.hpp
/// @brief The VAE's element-wise maths, written once for every backend (docs/vae.md): hidden
///        activations and their slopes, the per-element reconstruction and KL terms of −ELBO and
///        their derivatives, and the Adam update. Header-only, no Eigen, __host__ __device__
///        under nvcc, so the CUDA backend fuses exactly these formulas into its kernels.

#include <math.h>

#include "cardiobo/support/counter_rng.hpp"

namespace cardiobo {

/// @brief Hidden-layer activation. The paper's is the logistic sigmoid; the seed authors' later
///        code used ELU (α = 1).
enum class VaeActivation { Sigmoid, Elu, Softplus };

/// @brief Observation model p(x|z). Bernoulli (the paper): x ∈ [0, 1], decoder logits through a
///        logistic. Gaussian (the authors' later code): unit variance, identity output, i.e.
///        squared error.
enum class VaeLikelihood { Bernoulli, Gaussian };

namespace vae_math {

// float/double overloads of the C maths functions: ::expf and friends exist both on the host and
// in CUDA device code, unlike std::exp.
CARDIOBO_HOST_DEVICE inline float exp_of(float a) { return ::expf(a); }
CARDIOBO_HOST_DEVICE inline double exp_of(double a) { return ::exp(a); }
CARDIOBO_HOST_DEVICE inline float expm1_of(float a) { return ::expm1f(a); }
CARDIOBO_HOST_DEVICE inline double expm1_of(double a) { return ::expm1(a); }
CARDIOBO_HOST_DEVICE inline float log1p_of(float a) { return ::log1pf(a); }
CARDIOBO_HOST_DEVICE inline double log1p_of(double a) { return ::log1p(a); }
CARDIOBO_HOST_DEVICE inline float sqrt_of(float a) { return ::sqrtf(a); }
CARDIOBO_HOST_DEVICE inline double sqrt_of(double a) { return ::sqrt(a); }
CARDIOBO_HOST_DEVICE inline float abs_of(float a) { return ::fabsf(a); }
CARDIOBO_HOST_DEVICE inline double abs_of(double a) { return ::fabs(a); }

// a·b + c with one rounding where the hardware fuses (always on a GPU, with FMA on x86), else two.
// Written out where a formula adds two products: left to the compiler, contraction may fuse either
// one, and nvcc and g++ (or a loop's scalar and vector copies) need not choose alike.
CARDIOBO_HOST_DEVICE inline float mul_add(float a, float b, float c) {
#if defined(__CUDA_ARCH__) || defined(__FMA__)
  return ::fmaf(a, b, c);
#else
  return a * b + c;
#endif
}
CARDIOBO_HOST_DEVICE inline double mul_add(double a, double b, double c) {
#if defined(__CUDA_ARCH__) || defined(__FMA__)
  return ::fma(a, b, c);
#else
  return a * b + c;
#endif
}

/// @brief The logistic 1/(1 + e^−a), evaluated so that e^|a| never overflows.
template <class T>
CARDIOBO_HOST_DEVICE inline T logistic(T a) {
  if (a >= T(0)) return T(1) / (T(1) + exp_of(-a));
  const T e = exp_of(a);
  return e / (T(1) + e);
}

/// @brief log(1 + e^a) without overflow: max(a, 0) + log1p(e^−|a|).
template <class T>
CARDIOBO_HOST_DEVICE inline T softplus(T a) {
  return (a > T(0) ? a : T(0)) + log1p_of(exp_of(-abs_of(a)));
}

/// @brief The activation of pre-activation @p a.
template <class T>
CARDIOBO_HOST_DEVICE inline T activate(VaeActivation kind, T a) {
  switch (kind) {
    case VaeActivation::Sigmoid: return logistic(a);
    case VaeActivation::Elu: return a > T(0) ? a : expm1_of(a);
    case VaeActivation::Softplus: return softplus(a);
  }
  return a;
}

/// @brief dy/da expressed through the output y alone, so the backward pass needs only the stored
///        activations: sigmoid y(1 − y); ELU 1 for y > 0, else y + 1 (= e^a); softplus
///        1 − e^−y (= logistic(a)), as −expm1(−y) to keep its accuracy for small y.
template <class T>
CARDIOBO_HOST_DEVICE inline T activation_slope(VaeActivation kind, T y) {
  switch (kind) {
    case VaeActivation::Sigmoid: return y * (T(1) - y);
    case VaeActivation::Elu: return y > T(0) ? T(1) : y + T(1);
    case VaeActivation::Softplus: return -expm1_of(-y);
  }
  return T(1);
}

/// @brief −log p(x | logit l) of one element for a Bernoulli with mean logistic(l), extended to
///        soft targets x ∈ [0, 1] (binary cross-entropy with logits): max(l, 0) − l x +
///        log1p(e^−|l|), the stable form of −x log σ(l) − (1 − x) log(1 − σ(l)).
template <class T>
CARDIOBO_HOST_DEVICE inline T bernoulli_nll(T logit, T x) {
  return (logit > T(0) ? logit : T(0)) - logit * x + log1p_of(exp_of(-abs_of(logit)));
}

/// @brief ∂(bernoulli_nll)/∂l = σ(l) − x.
template <class T>
CARDIOBO_HOST_DEVICE inline T bernoulli_nll_slope(T logit, T x) {
  return logistic(logit) - x;
}

/// @brief bernoulli_nll and (into @p slope) bernoulli_nll_slope together, sharing one e^−|l| (the
///        same values as the two functions; the training pass needs both for every element).
template <class T>
CARDIOBO_HOST_DEVICE inline T bernoulli_nll_with_slope(T logit, T x, T& slope) {
  const T e = exp_of(-abs_of(logit));
  slope = (logit >= T(0) ? T(1) / (T(1) + e) : e / (T(1) + e)) - x;
  return (logit > T(0) ? logit : T(0)) - logit * x + log1p_of(e);
}

/// @brief −log p(x | mean m) of one element for a unit-variance Gaussian, without the constant
///        ½ log 2π: ½ (x − m)².
template <class T>
CARDIOBO_HOST_DEVICE inline T gaussian_nll(T mean, T x) {
  const T r = x - mean;
  return T(0.5) * r * r;
}

/// @brief One latent component's KL(N(μ, σ²) ‖ N(0, 1)) = ½ (μ² + σ² − 1 − log σ²) from μ and
///        log σ² (Kingma & Welling 2014, appendix B; the paper's Eq. 2).
template <class T>
CARDIOBO_HOST_DEVICE inline T kl_term(T mean, T log_variance) {
  return T(0.5) * (mean * mean + exp_of(log_variance) - T(1) - log_variance);
}

/// @brief Adam's constants for one step t ≥ 1, the bias corrections 1/(1 − β^t) computed once
///        per step on the host (Kingma & Ba 2015, Algorithm 1).
struct AdamCoefficients {
  double learning_rate, beta1, beta2, epsilon, correction1, correction2;
};

/// @brief One Adam update of parameter @p p with gradient @p g and moments @p m, @p v
///        (Kingma & Ba 2015, Algorithm 1, in its plain form with ε added to √v̂):
///        m ← β₁m + (1−β₁)g, v ← β₂v + (1−β₂)g², p ← p − α m̂/(√v̂ + ε).
template <class T>
CARDIOBO_HOST_DEVICE inline void adam_update(T& p, T& m, T& v, T g, const AdamCoefficients& c) {
  m = mul_add(T(c.beta1), m, T(1.0 - c.beta1) * g);
  v = mul_add(T(c.beta2), v, T(1.0 - c.beta2) * g * g);
  const T m_hat = m * T(c.correction1), v_hat = v * T(c.correction2);
  p -= T(c.learning_rate) * m_hat / (sqrt_of(v_hat) + T(c.epsilon));
}

}  // namespace vae_math
}  // namespace cardiobo
