#pragma once
/// @file inference/bayes_opt.hpp
/// @brief The Bayesian-optimisation loop (docs/bayes-opt.md), independent of hearts: maximise a
///        black-box f over a box with a GP (gp.hpp) and expected improvement (acquisition.hpp),
///        q proposals per iteration chosen greedily with the Kriging believer (Ginsbourger, Le Riche
///        & Carraro 2010, "Kriging is well-suited to parallelize optimization"). Every random choice
///        is a pure function of (seed, iteration), so the plain-data state is all a resumed run
///        needs. docs/bayes-opt.md describes the loop and its measured quality.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "cardiobo/inference/acquisition.hpp"
#include "cardiobo/inference/gp.hpp"
#include "cardiobo/learning/latent_prior.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief Draws the initial design: @p count points (rows) in the box from @p seed.
using InitialDesignSampler = std::function<MatrixRM(long count, std::uint64_t seed)>;
/// @brief The settings of one BO run.
struct BayesOptOptions {
  SearchBox box = SearchBox::cube(2, -4.0, 4.0);
  long initial_points = 5;            ///< n0 (docs/estimate.md: 5 for d = 2, 10 for d = 5)
  InitialDesignSampler initial_sampler;  ///< empty: a randomised Halton design uniform in the box
  long budget = 105;                  ///< evaluations in all, the initial design included
  long batch_size = 1;                ///< q; 1 reproduces the paper
  AcquisitionOptions acquisition;
  std::uint64_t seed = 0;
  /// Multi-start hyperparameter fits (previous optimum, default, quasi-random starts) on every
  /// k-th GP iteration; in between a single L-BFGS-B run from the previous optimum (a warm refit).
  long full_refit_every = 5;
  long hyperparameter_random_starts = 4;
  /// Lower bound of the GP's noise variance σ_n², in standardised-output units: the objective is
  /// deterministic, so the default lets the GP interpolate; a larger floor smooths it.
  double noise_variance_min = 1e-6;
};

/// @brief Throws InputError on a bad box, n0 < 1, budget < n0, q < 1, or inconsistent
///        acquisition settings; @p context names the caller.
void check_bayes_opt_options(const BayesOptOptions& options, const char* context);

/// @brief Everything a run has done, as plain arrays (HDF5-ready). Row order is evaluation order.
struct BayesOptState {
  MatrixRM points;                 ///< n × d evaluated points
  Eigen::VectorXd values;          ///< n values of f
  std::vector<long> point_iteration;  ///< the iteration that proposed each point (0: initial design)
  /// One row per iteration: the GP's θ = (log s², log ℓ_1..ℓ_d, log σ_n²) used to propose its
  /// points; NaN for the initial design, which has no GP.
  MatrixRM hyperparameters;
  long iterations = 0;             ///< completed propose/observe rounds; the next round's RNG index

  long evaluations() const { return values.size(); }
  /// @brief The index of the best (largest) value; −1 before any evaluation.
  long best_index() const;
};

/// @brief True when @p a and @p b hold bit-identical points, values, iterations and
///        hyperparameters (NaN rows compare equal).
bool same_trace(const BayesOptState& a, const BayesOptState& b);

/// @brief What one round proposes.
struct BayesOptProposal {
  MatrixRM points;                  ///< q' × d, q' = min(q, budget − n) (the initial design: n0 − n)
  Eigen::VectorXd hyperparameters;  ///< θ of the GP used; NaN for the initial design
  Eigen::VectorXd log_acquisition;  ///< log EI of each point when chosen (Kriging believer); NaN for the design
};

/// @brief The initial design while n < n0, else q points by maximising EI sequentially: after each
///        choice the GP is conditioned on the fantasy y = μ(z) (rank-1 update, hyperparameters
///        kept) and f⁺ = max(f⁺, μ(z)) — the Kriging believer. Empty when the budget is spent.
///        A pure function of (@p state, @p options). Throws InputError on a state that does not
///        match the options (dimension, sizes).
BayesOptProposal propose(const BayesOptState& state, const BayesOptOptions& options);

/// @brief Appends @p proposal's points with their @p values and θ and advances the iteration.
///        Throws InputError on a size mismatch or a non-finite value (naming the point).
void observe(BayesOptState& state, const BayesOptProposal& proposal, const Eigen::VectorXd& values);

/// @brief An InitialDesignSampler drawing from the mixture @p prior (component by weight, then a
///        Gaussian draw), redrawing points outside @p box up to 100 times and clamping after that.
///        Counter-based, so a pure function of its seed.
InitialDesignSampler prior_sampler(const GaussianMixture& prior, const SearchBox& box);

}  // namespace cardiobo
