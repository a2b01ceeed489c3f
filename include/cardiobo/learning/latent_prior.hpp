#pragma once
/// @file learning/latent_prior.hpp
/// @brief Priors on the VAE's latent space, built from the encoder's outputs over the training set
///        (docs/latent-priors.md; the paper's "Probabilistic modeling of the latent code"): the isotropic
///        N(0, I), Post-1 (one moment-matched Gaussian) and Post-K (K Gaussians by Bregman k-means),
///        and the Mahalanobis penalty that the prior-informed EI of §2.7 adds to f⁺.
///        The formulas and choices are explained in docs/latent-priors.md.
///
/// Input convention: the encoder's outputs are n × d row-major matrices, row i holding μ_i and
/// log σ²_i of the diagonal Gaussian q(z | θ_i) = N(μ_i, diag σ²_i).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A Gaussian mixture Σ_k w_k N(μ_k, Σ_k) with full covariances; a plain value type.
///        Validated (sizes, weights summing to 1, symmetric positive-definite Σ_k) when a
///        GaussianMixtureDensity is built from it.
struct GaussianMixture {
  std::vector<double> weights;
  std::vector<Eigen::VectorXd> means;
  std::vector<Eigen::MatrixXd> covariances;

  long components() const { return static_cast<long>(weights.size()); }
  long dimension() const { return means.empty() ? 0 : static_cast<long>(means.front().size()); }
};

/// @brief A validated GaussianMixture with each Σ_k's Cholesky factor precomputed, for the many
///        evaluations of the acquisition function.
class GaussianMixtureDensity {
 public:
  /// @brief Throws InputError on inconsistent sizes, non-finite entries, negative weights, weights
  ///        not summing to 1, or a Σ_k that is not symmetric positive-definite (Cholesky fails).
  explicit GaussianMixtureDensity(GaussianMixture mixture);

  /// @brief log Σ_k w_k N(z; μ_k, Σ_k), by log-sum-exp so that it stays finite far from the means.
  double log_density(const Eigen::VectorXd& z) const;
  /// @brief Σ_k w_k (z − μ_k)ᵀ Σ_k⁻¹ (z − μ_k): the sum in ε(z) = −f⁺ · prior_penalty(z) (paper §3.2,
  ///        "Acquisition function informed by VAE-encoded knowledge"; docs/latent-priors.md).
  double prior_penalty(const Eigen::VectorXd& z) const;
  /// @brief ∇_z prior_penalty = 2 Σ_k w_k Σ_k⁻¹ (z − μ_k), for the acquisition's local refinement.
  Eigen::VectorXd prior_penalty_gradient(const Eigen::VectorXd& z) const;

  const GaussianMixture& mixture() const { return mixture_; }
  long dimension() const { return mixture_.dimension(); }
  long components() const { return mixture_.components(); }

 private:
  void check_point(const Eigen::VectorXd& z) const;

  GaussianMixture mixture_;
  std::vector<Eigen::LLT<Eigen::MatrixXd>> cholesky_;
  std::vector<double> log_normaliser_;  ///< log w_k − ½ (d log 2π + log det Σ_k)
};

/// @brief KL(p ‖ q) between two Gaussians p = N(μ_p, Σ_p), q = N(μ_q, Σ_q), in nats:
///        ½ [tr(Σ_q⁻¹ Σ_p) + (μ_q − μ_p)ᵀ Σ_q⁻¹ (μ_q − μ_p) − d + log det Σ_q − log det Σ_p].
///        Throws InputError on mismatched sizes or a covariance that is not positive-definite.
double kl_divergence(const Eigen::VectorXd& mean_p, const Eigen::MatrixXd& covariance_p,
                     const Eigen::VectorXd& mean_q, const Eigen::MatrixXd& covariance_q);

/// @brief A fitted prior and the components whose covariance needed the eigenvalue floor
///        (docs/latent-priors.md, "Numerical care"); each floor is also logged as a warning.
struct LatentPriorFit {
  GaussianMixture mixture;
  std::vector<long> floored_components;
};

/// @brief The result of Bregman k-means (postk_prior).
struct PostKFit {
  GaussianMixture mixture;             ///< K' = min(K, n) components, weights = member fractions
  std::vector<long> floored_components;
  std::vector<long> assignments;       ///< cluster of each encoder output, 0..K'−1
  /// Mean KL(p_i ‖ q_{c(i)}) in nats after each centroid update; never increases (see docs).
  std::vector<double> objective;
  long iterations = 0;                 ///< assignment + update rounds run
  bool converged = false;              ///< assignments stopped changing before max_iterations
  long reseeded_clusters = 0;          ///< empty clusters re-seeded from the farthest point, in all
};

/// @brief The isotropic prior N(0, I_d) (the paper's "EI isotropic"; the VAE's own prior).
GaussianMixture isotropic_prior(long dimension);

/// @brief Post-1: the single Gaussian with the moments of the aggregate posterior
///        q(z) = (1/n) Σ_i N(μ_i, diag σ²_i): μ = mean μ_i, Σ = mean(diag σ²_i + μ_i μ_iᵀ) − μ μᵀ.
///        Throws InputError on n = 0, mismatched shapes or non-finite values.
LatentPriorFit post1_prior(const MatrixRM& means, const MatrixRM& log_variances);

/// @brief Post-K: reduces the n-component aggregate posterior to K Gaussians by k-means with the
///        Bregman divergence KL(p_i ‖ q_c) (assignment by least KL, centroids by moment matching,
///        greedy k-means++ start with D² sampling by the same divergence, deterministic per
///        @p seed on every platform); stops when assignments stop changing or after
///        @p max_iterations rounds (then logs a warning and reports converged = false).
///        K ≥ n gives the aggregate posterior itself (one cluster per output).
///        Throws InputError as post1_prior does, and for K < 1 or max_iterations < 1.
PostKFit postk_prior(const MatrixRM& means, const MatrixRM& log_variances, long components = 10,
                     std::uint64_t seed = 0, long max_iterations = 100);

/// @brief The three latent priors (docs/latent-priors.md) fitted to the encoder's outputs over the
///        training split, and how the Post-K fit went: what a VAE file stores (vae_file.hpp) and
///        what an estimation searches with (estimate.hpp).
struct VaePriors {
  GaussianMixture isotropic, post1, postk;
  std::vector<double> postk_objective;       ///< mean KL to the assigned centroid, per iteration
  std::vector<std::int32_t> postk_assignments;  ///< cluster of each training-split sample
  long postk_iterations = 0;
  bool postk_converged = false;
  std::uint64_t postk_seed = 0;
};

/// @brief A GaussianMixture as flat arrays for HDF5 datasets: weights (K), means (K × d),
///        covariances (K × d × d), all row-major (C order: component, row, column).
struct GaussianMixtureArrays {
  long components = 0;
  long dimension = 0;
  std::vector<double> weights;
  std::vector<double> means;
  std::vector<double> covariances;
};

/// @brief Flattens @p mixture; throws InputError when its members' sizes disagree.
GaussianMixtureArrays flatten_mixture(const GaussianMixture& mixture);
/// @brief The inverse of flatten_mixture; throws InputError when the array lengths do not match
///        K, K·d and K·d·d. (Positive-definiteness is checked by GaussianMixtureDensity.)
GaussianMixture unflatten_mixture(const GaussianMixtureArrays& arrays);

}  // namespace cardiobo
