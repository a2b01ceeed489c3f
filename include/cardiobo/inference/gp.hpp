#pragma once
/// @file inference/gp.hpp
/// @brief Gaussian-process regression for the Bayesian optimisation in the latent space
///        (docs/bayes-opt.md; Rasmussen & Williams, "Gaussian Processes for Machine Learning", 2006,
///        ch. 2 and §5.4): zero mean on standardised outputs, anisotropic Matérn 5/2 plus noise,
///        hyperparameters by multi-start L-BFGS-B on the log marginal likelihood with analytic
///        gradients, Cholesky with jitter escalation, predictions with z-gradients, and the
///        bordered-Cholesky rank-1 update the Kriging believer needs. The box and the quasi-random
///        points shared by the whole BO module live here too. docs/bayes-opt.md has the formulas.

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief An axis-aligned box [lower, upper] ⊂ R^d (the search space; [−4, 4]^d in docs/estimate.md).
struct SearchBox {
  Eigen::VectorXd lower;
  Eigen::VectorXd upper;

  long dimension() const { return static_cast<long>(lower.size()); }
  Eigen::VectorXd width() const { return upper - lower; }
  /// @brief The cube [low, high]^d.
  static SearchBox cube(long dimension, double low, double high);
};

/// @brief Throws InputError unless @p box has matching, finite bounds with lower < upper and d ≥ 1;
///        @p context names the caller in the message.
void check_box(const SearchBox& box, const char* context);

/// @brief @p count points of a randomised Halton sequence in the unit cube [0, 1)^d (row i = point
///        i): the radical inverses in the first d primes of indices offset + i, shifted modulo 1
///        (Cranley–Patterson rotation), offset and shift drawn from (@p seed, @p stream) by the
///        counter-based generator — a pure function of its arguments. d ≤ 32.
MatrixRM halton_points(long count, long dimension, std::uint64_t seed, std::uint64_t stream);

/// @brief The unit-cube points @p unit mapped affinely onto @p box.
MatrixRM scale_to_box(const MatrixRM& unit, const SearchBox& box);

/// @brief The Matérn 5/2 correlation of the scaled distance r ≥ 0: (1 + √5 r + 5r²/3) e^(−√5 r).
double matern52(double r);

/// @brief Kernel hyperparameters in log space, θ = (log s², log ℓ_1 … log ℓ_d, log σ_n²): the
///        vector the L-BFGS-B fit works on. s² and σ_n² are in standardised-output units.
struct GpHyperparameters {
  double log_signal_variance = 0.0;
  Eigen::VectorXd log_length_scales;
  double log_noise_variance = -9.210340371976184;  ///< log 1e-4

  long dimension() const { return static_cast<long>(log_length_scales.size()); }
  /// @brief θ as one vector of length d + 2, in the order above.
  Eigen::VectorXd to_vector() const;
  static GpHyperparameters from_vector(const Eigen::VectorXd& theta);
};

/// @brief Bounds of the hyperparameter search, in natural units (the search runs between their logs).
struct GpHyperparameterBounds {
  double signal_variance_min = 1e-3;
  double signal_variance_max = 1e3;
  Eigen::VectorXd length_scale_min;  ///< one per input dimension
  Eigen::VectorXd length_scale_max;
  double noise_variance_min = 1e-6;
  double noise_variance_max = 1e-1;

  /// @brief Lower and upper bounds of θ (length d + 2).
  Eigen::VectorXd lower_log() const;
  Eigen::VectorXd upper_log() const;
};

/// @brief Bounds relative to @p box: ℓ_d ∈ [0.01, 10]·width_d, s² ∈ [1e-3, 1e3], σ_n² ∈ [1e-6, 1e-1]
///        (docs/bayes-opt.md, "Hyperparameters").
GpHyperparameterBounds default_hyperparameter_bounds(const SearchBox& box);

/// @brief The deterministic start of every fit: s² = 1, ℓ_d = 0.2·width_d, σ_n² = 1e-4.
GpHyperparameters default_hyperparameters(const SearchBox& box);

/// @brief y ↦ (y − mean)/scale; scale is the sample standard deviation (1 when it is 0 or n = 1).
struct GpStandardisation {
  double mean = 0.0;
  double scale = 1.0;
  static GpStandardisation of(const Eigen::VectorXd& values);
};

/// @brief The posterior of the latent function f at one point, in output units.
struct GpPrediction {
  double mean = 0.0;
  double variance = 0.0;  ///< of f (the noise-free function), clamped at ≥ 0
};

/// @brief GpPrediction with its gradients with respect to the input point.
struct GpPredictionGradient {
  double mean = 0.0;
  double variance = 0.0;
  Eigen::VectorXd mean_gradient;
  Eigen::VectorXd variance_gradient;  ///< zero where the variance was clamped at 0
};

/// @brief The log marginal likelihood of standardised outputs and its gradient with respect to θ.
struct GpLogLikelihood {
  double value = 0.0;
  Eigen::VectorXd gradient;  ///< ∂/∂θ, length d + 2
  double jitter = 0.0;       ///< added to the diagonal so that the Cholesky factorisation succeeded
};

/// @brief log p(y | Z, θ) = −½ yᵀK⁻¹y − ½ log det K − (n/2) log 2π with K = K_f + σ_n² I (R&W eq. 2.30)
///        and its gradient ½ tr((ααᵀ − K⁻¹) ∂K/∂θ_j), α = K⁻¹y (R&W eq. 5.9), for @p values that are
///        already standardised. Throws InputError on mismatched sizes or non-finite input.
GpLogLikelihood gp_log_marginal_likelihood(const MatrixRM& points, const Eigen::VectorXd& values,
                                           const GpHyperparameters& hyperparameters);

/// @brief A GP conditioned on n observations with fixed hyperparameters. Holds the Cholesky factor
///        L of K (+ jitter) and α = K⁻¹ỹ; predictions cost O(n d + n²) per point.
class GaussianProcess {
 public:
  /// @brief Standardises @p values by their own mean and standard deviation.
  GaussianProcess(MatrixRM points, Eigen::VectorXd values, GpHyperparameters hyperparameters);
  /// @brief Uses the given standardisation (a refit-free update keeps the old one).
  ///        Throws InputError on mismatched sizes, non-finite input, n = 0 or scale ≤ 0; Error
  ///        when K is not positive-definite even with a relative jitter of 1e-4.
  GaussianProcess(MatrixRM points, Eigen::VectorXd values, GpHyperparameters hyperparameters,
                  GpStandardisation standardisation);

  /// @brief Of the standardised outputs (the quantity the fit maximises).
  double log_marginal_likelihood() const;
  GpPrediction predict(const Eigen::VectorXd& z) const;
  GpPredictionGradient predict_with_gradient(const Eigen::VectorXd& z) const;
  /// @brief Means and variances at the rows of @p z (one triangular solve for all of them).
  void predict_many(const MatrixRM& z, Eigen::VectorXd& mean, Eigen::VectorXd& variance) const;

  /// @brief Conditions on one more observation without refitting the hyperparameters or the
  ///        standardisation: the bordered Cholesky update L' = [L 0; lᵀ √(c − lᵀl)], l = L⁻¹k
  ///        (O(n²)). Falls back to a full factorisation (with jitter escalation) when the new
  ///        pivot is not positive, e.g. for a point that duplicates a noise-free one.
  void add_point(const Eigen::VectorXd& z, double value);

  const MatrixRM& points() const { return points_; }
  const Eigen::VectorXd& values() const { return values_; }
  const GpHyperparameters& hyperparameters() const { return hyperparameters_; }
  const GpStandardisation& standardisation() const { return standardisation_; }
  /// @brief The prior variance s² of f in output units (s² · scale²).
  double prior_variance() const;
  /// @brief The diagonal jitter of the current factorisation (0 when none was needed).
  double jitter() const { return jitter_; }
  long size() const { return points_.rows(); }
  long dimension() const { return points_.cols(); }

 private:
  void factorise();
  Eigen::VectorXd kernel_vector(const Eigen::VectorXd& scaled_z) const;

  MatrixRM points_;
  Eigen::VectorXd values_;
  GpHyperparameters hyperparameters_;
  GpStandardisation standardisation_;
  double signal_variance_ = 1.0;
  double noise_variance_ = 0.0;
  Eigen::VectorXd inverse_length_scales_;
  Eigen::MatrixXd scaled_points_;  ///< points_ ∘ 1/ℓ, n × d
  Eigen::MatrixXd lower_;          ///< Cholesky factor of K + jitter·I
  Eigen::VectorXd alpha_;          ///< K⁻¹ ỹ
  double jitter_ = 0.0;
};

/// @brief How fit_gaussian_process searches θ.
struct GpFitOptions {
  GpHyperparameterBounds bounds;
  /// A start from a previous fit (warm start), clamped into the bounds; first in the list.
  std::optional<GpHyperparameters> previous;
  /// The fixed default start (default_hyperparameters of the box the bounds came from).
  std::optional<GpHyperparameters> default_start;
  /// Further starts from a randomised Halton sequence in the log-bounds box.
  long quasi_random_starts = 4;
  std::uint64_t seed = 0;
  std::uint64_t stream = 0;  ///< e.g. the BO iteration, so every fit draws its own starts
  long max_evaluations_per_start = 200;
};

/// @brief The best fit over all starts.
struct GpFit {
  GaussianProcess gp;
  double log_marginal_likelihood = 0.0;
  long evaluations = 0;  ///< LML evaluations over all starts
  long starts = 0;
};

/// @brief Maximises the log marginal likelihood over θ within the bounds by L-BFGS-B (NLopt
///        LD_LBFGS) from each start, and returns the GP at the best θ. Deterministic for given
///        options. Throws InputError on bad data or bounds, or when no start is given.
GpFit fit_gaussian_process(const MatrixRM& points, const Eigen::VectorXd& values, const GpFitOptions& options);

}  // namespace cardiobo
