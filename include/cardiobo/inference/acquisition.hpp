#pragma once
/// @file inference/acquisition.hpp
/// @brief Expected improvement for maximising f (docs/bayes-opt.md; Jones, Schonlau & Welch 1998,
///        "Efficient global optimization of expensive black-box functions"; the paper's eq. for
///        EI(z) against f⁺ + ε(z)): the plain `ei` and the prior-informed `ei-iso`, `ei-post1`,
///        `ei-postK`, evaluated as log-EI in a form that stays finite where EI underflows (Ament et
///        al. 2023, "Unexpected improvements to expected improvement"), and its maximisation over a
///        box by quasi-random candidates plus L-BFGS-B refinements. docs/bayes-opt.md has the
///        formulas and choices.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

#include "cardiobo/inference/gp.hpp"
#include "cardiobo/learning/latent_prior.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief The acquisition variants of the paper (§3.2 and the experiments).
enum class AcquisitionKind {
  Ei,           ///< `ei`: ε = ξ·|f⁺| (a constant)
  EiIsotropic,  ///< `ei-iso`: ε(z) = −f⁺ (z ᵀ z), the prior N(0, I)
  EiPost1,      ///< `ei-post1`: ε(z) from the Post-1 Gaussian
  EiPostK,      ///< `ei-postK`: ε(z) from the Post-K mixture
};

/// @brief "ei", "ei-iso", "ei-post1" or "ei-postK"; throws InputError on anything else.
AcquisitionKind parse_acquisition_kind(const std::string& name);
std::string acquisition_kind_name(AcquisitionKind kind);

/// @brief EI of f ~ N(mean, sd²) over @p target: (μ − τ)Φ(u) + σφ(u), u = (μ − τ)/σ (Jones et al.
///        1998, eq. 15). Underflows to 0 for u ≲ −38; use log_expected_improvement there. sd > 0.
double expected_improvement(double mean, double sd, double target);

/// @brief log h(u), h(u) = φ(u) + uΦ(u), finite for every u with u² representable: direct for
///        u > −10 (relative error ≲ ε·u⁴/2 ≤ 6e-13 from the cancellation), else
///        −u²/2 − ½log 2π + log g(−u) with the asymptotic Mills-ratio series
///        g(x) = x⁻²(1 − 3x⁻² + 15x⁻⁴ − …) (22 terms, truncation < 1e-17 relative for x ≥ 10).
double log_h(double u);
/// @brief d log h / du = Φ(u)/h(u) (h' = Φ), in the same two regimes.
double log_h_derivative(double u);
/// @brief log EI = log σ + log h(u); equals log(expected_improvement) wherever that is representable.
double log_expected_improvement(double mean, double sd, double target);

/// @brief How the acquisition is defined and maximised.
struct AcquisitionOptions {
  AcquisitionKind kind = AcquisitionKind::Ei;
  /// `ei`: ε = ξ·|f⁺|, the authors' τ = f⁺(1 − ξ) for f⁺ < 0 (docs/bayes-opt.md), ξ = 1e-4.
  double xi = 1e-4;
  /// The mixture of ε(z) for `ei-post1` and `ei-postK` (required there; `ei-iso` uses N(0, I)).
  std::shared_ptr<const GaussianMixtureDensity> prior;
  long candidates = 500;          ///< quasi-random candidates in the box (≥ 1)
  long local_starts = 10;         ///< L-BFGS-B refinements from the best distinct candidates
  long max_local_evaluations = 100;
  /// A point whose box-scaled distance ‖(z − x)/width‖_∞ to an evaluated or pending point is below
  /// this is a duplicate and is never proposed.
  double duplicate_tolerance = 1e-6;
};

/// @brief EI(z) of one GP against τ(z) = f⁺ + ε(z). Keeps a reference to @p gp and a copy of the
///        prior pointer: the GP must outlive it.
class ExpectedImprovement {
 public:
  /// @brief Throws InputError when a prior-informed kind lacks its prior or the prior's dimension
  ///        is not the GP's, or when @p incumbent (f⁺) is not finite.
  ExpectedImprovement(const GaussianProcess& gp, double incumbent, const AcquisitionOptions& options);

  /// @brief τ(z) = f⁺ + ε(z).
  double target(const Eigen::VectorXd& z) const;
  Eigen::VectorXd target_gradient(const Eigen::VectorXd& z) const;
  /// @brief log EI(z); σ² is floored at 1e-12 of the GP's prior variance so that it stays finite at
  ///        evaluated points.
  double log_value(const Eigen::VectorXd& z) const;
  /// @brief log EI(z) and ∇_z log EI.
  double log_value(const Eigen::VectorXd& z, Eigen::VectorXd& gradient) const;
  /// @brief log EI at each row of @p z.
  Eigen::VectorXd log_values(const MatrixRM& z) const;

  double incumbent() const { return incumbent_; }
  const GaussianProcess& gp() const { return gp_; }

 private:
  double penalty(const Eigen::VectorXd& z) const;
  Eigen::VectorXd penalty_gradient(const Eigen::VectorXd& z) const;
  double variance_floor() const;

  const GaussianProcess& gp_;
  double incumbent_;
  AcquisitionKind kind_;
  double xi_;
  std::shared_ptr<const GaussianMixtureDensity> prior_;
};

/// @brief The maximiser found and how.
struct AcquisitionMaximum {
  Eigen::VectorXd point;
  double log_value = 0.0;
  bool refined = false;  ///< the point came from an L-BFGS-B refinement (not a raw candidate)
  long evaluations = 0;  ///< acquisition evaluations, candidates included
};

/// @brief Maximises log EI over @p box: @p options.candidates randomised-Halton candidates from
///        (@p seed, @p stream), then L-BFGS-B (NLopt LD_LBFGS) on log EI with its analytic gradient
///        from the best @p options.local_starts distinct non-duplicate candidates; returns the best
///        non-duplicate point (the rows of @p avoid are the evaluated and pending points).
///        Throws InputError on a box or @p avoid of another dimension, and Error when every
///        candidate is a duplicate.
AcquisitionMaximum maximise_acquisition(const ExpectedImprovement& acquisition, const SearchBox& box,
                                        const MatrixRM& avoid, const AcquisitionOptions& options, std::uint64_t seed,
                                        std::uint64_t stream);

}  // namespace cardiobo
