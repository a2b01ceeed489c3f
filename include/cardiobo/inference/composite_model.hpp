#pragma once
/// @file inference/composite_model.hpp
/// @brief BO of a composite objective (Astudillo & Frazier, ICML 2019, "Bayesian optimization of
///        composite functions"). The misfit f(z) = −‖y* − h(z)‖² is a known
///        function of the simulated ECG h(z) (flattened, m = T × L values), so the model is of h,
///        not of f: the evaluated outputs' leading principal components, one GP per component
///        score, and f's expected improvement under that model by a sample average over the GPs'
///        posteriors with fixed base normals (smooth in z, deterministic for a seed).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "cardiobo/inference/gp.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

struct CompositeModelOptions {
  long max_components = 8;            ///< k ≤ this
  double explained_variance = 0.999;  ///< the fewest components explaining this share of the outputs' variance
  long hyperparameter_random_starts = 4;
  long ei_samples = 128;              ///< base normals of the sample-average EI
  std::uint64_t seed = 1;
};

/// @brief The PCA-GP model of h over a search box, for one target y*.
class CompositeModel {
 public:
  /// @brief Fits the model to outputs @p outputs (n × m, row i = h(points row i)) of the n ≥ 2
  ///        evaluated @p points (n × d) in @p box, for the target @p target (m). InputError on
  ///        mismatched sizes or non-finite input.
  CompositeModel(const MatrixRM& points, const MatrixRM& outputs, const Eigen::VectorXd& target, const SearchBox& box,
                 const CompositeModelOptions& options);

  long components() const { return static_cast<long>(gps_.size()); }
  /// @brief The model's mean of h(z) (m values).
  Eigen::VectorXd mean_output(const Eigen::VectorXd& z) const;
  /// @brief The mean and variance of each component score at z (k each).
  void scores(const Eigen::VectorXd& z, Eigen::VectorXd& mean, Eigen::VectorXd& variance) const;
  /// @brief E[f(z)] under the model: −Σ_j ((a_j − μ_j)² + s_j²) − r², a = Vᵀ(y* − ȳ), r² the
  ///        target's part outside the components.
  double mean_misfit(const Eigen::VectorXd& z) const;
  /// @brief EI of f(z) over @p incumbent by the average over the fixed base normals ε_s:
  ///        mean_s max(0, −‖a − μ − s∘ε_s‖² − r² − incumbent).
  double expected_improvement(const Eigen::VectorXd& z, double incumbent) const;
  /// @brief The same EI by @p samples fresh normals of (@p seed): an independent Monte Carlo
  ///        estimate, for checking the sample average.
  double expected_improvement_monte_carlo(const Eigen::VectorXd& z, double incumbent, long samples,
                                          std::uint64_t seed) const;

 private:
  Eigen::VectorXd mean_;        ///< ȳ, m
  MatrixRM basis_;              ///< V, m × k, orthonormal columns
  Eigen::VectorXd target_scores_;  ///< a = Vᵀ(y* − ȳ), k
  double outside_ = 0.0;        ///< r² = ‖(I − VVᵀ)(y* − ȳ)‖²
  std::vector<GaussianProcess> gps_;
  MatrixRM base_normals_;       ///< ei_samples × k
};

/// @brief The maximiser of the composite EI over @p box: @p candidates randomised-Halton points of
///        (@p seed, @p stream), then NLopt's derivative-free BOBYQA from the best @p local_starts
///        of them; never a point within 1e-6 (box-scaled ∞-norm) of a row of @p avoid. Error when
///        every candidate is such a duplicate.
Eigen::VectorXd maximise_composite_ei(const CompositeModel& model, double incumbent, const SearchBox& box,
                                      const MatrixRM& avoid, long candidates, long local_starts, std::uint64_t seed,
                                      std::uint64_t stream);

}  // namespace cardiobo
