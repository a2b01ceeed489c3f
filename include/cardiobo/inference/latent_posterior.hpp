#pragma once
/// @file inference/latent_posterior.hpp
/// @brief How sure an estimate is: the posterior over the latent code z
///        given the measured ECG, p(z | Y) ∝ p(Y | z) N(z; 0, I), sampled by random-walk
///        Metropolis on a surrogate of the misfit, and decoded into a per-node probability of
///        infarct. The likelihood is Gaussian in the ECG residual with the noise variance
///        estimated at the best fit, σ̂² = ‖Y − Y(ẑ)‖²/n, and the n samples counted as the n_eff
///        independent ones they are worth (the ECG is smooth in time and across leads):
///        log p(Y | z) = −(n_eff / 2) ‖Y − Y(z)‖² / ‖Y − Y(ẑ)‖² + const, optionally tempered by
///        T > 0 (docs/study.md, "Uncertainty").

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief The effective number of independent samples of a residual R (T samples × L leads):
///        T / τ × L_eff, with τ the integrated autocorrelation time of the residual in time
///        (1 + 2 Σ ρ_k over the initial positive sequence of Geyer 1992, ρ_k pooled over the leads)
///        and L_eff the participation ratio (Σλ)²/Σλ² of the eigenvalues λ of its lead
///        covariance. White noise gives ≈ T·L/(1 + L/T) (the sample eigenvalues' spread); one
///        waveform on every lead ≈ T/τ. At least 1.
double effective_sample_count(const MatrixRM& residual);

/// @brief Random-walk Metropolis settings.
struct MetropolisOptions {
  long samples = 2000;       ///< kept
  long burn_in = 2000;       ///< steps before the first kept one, during which the step adapts
  long thin = 5;             ///< steps per kept sample
  double initial_step = 0.5; ///< the proposal's standard deviation per coordinate, at the start
  double target_acceptance = 0.3;
  std::uint64_t seed = 1;
};

struct MetropolisChain {
  MatrixRM samples;          ///< samples × d
  double acceptance = 0.0;   ///< after burn-in
  double step = 0.0;         ///< the adapted proposal standard deviation
};

/// @brief Samples of the density exp(@p log_density) by random-walk Metropolis with N(0, s² I)
///        proposals from @p start; s adapts during burn-in only (Robbins–Monro on log s towards
///        the target acceptance), so the kept chain is a plain Metropolis chain. Deterministic
///        for a seed (counter-based normals). InputError on bad settings or a start of
///        non-finite density.
MetropolisChain sample_metropolis(const std::function<double(const Eigen::VectorXd&)>& log_density,
                                  const Eigen::VectorXd& start, const MetropolisOptions& options);

/// @brief P(infarct) per node: the fraction of the fields (N × S, one column per posterior
///        sample's decoded θ) in which the node lies at or above that field's own Otsu threshold,
///        the rule the estimate's Dice uses (metrics.hpp).
Eigen::VectorXd infarct_probability(const MatrixRM& theta_samples);

/// @brief A reliability table of probabilities against truth masks: bins [k/B, (k+1)/B) (the
///        last closed), each with its node count and the fraction of them truly infarcted.
///        Sums, not means, so that tables of several cases pool by adding (pool_reliability).
struct ReliabilityBin {
  double low = 0.0, high = 0.0;
  long nodes = 0;
  long infarcted = 0;
  double probability_sum = 0.0;

  double mean_probability() const { return nodes > 0 ? probability_sum / static_cast<double>(nodes) : 0.0; }
  double fraction_infarcted() const { return nodes > 0 ? static_cast<double>(infarcted) / static_cast<double>(nodes) : 0.0; }
};
std::vector<ReliabilityBin> reliability_table(const Eigen::VectorXd& probability, const std::vector<bool>& truth,
                                              long bins = 10);
/// @brief Adds @p table's counts into @p pooled (which takes @p table as it is when empty).
///        Throws InputError when the two have different bins.
void pool_reliability(std::vector<ReliabilityBin>& pooled, const std::vector<ReliabilityBin>& table);

/// @brief The first bin of @p table that holds at least @p min_share of its nodes and whose
///        fraction infarcted lies more than @p tolerance from its mean P; nullptr when none does
///        (the table is calibrated by issue 34's rule: 1 % of the nodes, 0.1).
const ReliabilityBin* miscalibrated_bin(const std::vector<ReliabilityBin>& table, double min_share = 0.01,
                                        double tolerance = 0.1);

/// @brief The Brier score mean over nodes of (P − 1[infarct])²: 0 for certainty that is right,
///        0.25 for P = ½ everywhere. InputError on mismatched sizes.
double brier_score(const Eigen::VectorXd& probability, const std::vector<bool>& truth);

/// @brief P(infarct) of a set of cases scored against their truths: the Dice of each case's
///        P ≥ ½ map, the Brier score over every node, the reliability table pooled over the cases.
struct ProbabilityScore {
  std::vector<double> half_dice;  ///< per case
  double brier = 0.0;
  long nodes = 0;
  std::vector<ReliabilityBin> reliability;
};
/// @brief InputError on no cases or mismatched sizes.
ProbabilityScore score_infarct_probability(const std::vector<Eigen::VectorXd>& probability,
                                           const std::vector<std::vector<bool>>& infarcted);

/// The likelihood's temperature when none is given: untempered, since no temperature calibrates
/// P(infarct) on the CI twins (docs/results.md, "Calibration").
inline constexpr double kDefaultPosteriorTemperature = 1.0;

/// @brief The uncertainty of a finished latent search.
struct LatentUncertaintyOptions {
  MetropolisOptions chain;        ///< its kept samples are decoded
  long hyperparameter_starts = 20;  ///< quasi-random starts of the surrogate's fit
  /// T of the tempered likelihood p(Y | z)^(1/T): T > 1 widens the posterior for the errors the
  /// noise estimate at the best fit does not see — the decoder's approximation of the infarct and
  /// the model's of the heart — which make the untempered posterior confidently wrong.
  double temperature = kDefaultPosteriorTemperature;
};
struct LatentUncertainty {
  Eigen::VectorXd infarct_probability;  ///< N
  double effective_samples = 0.0;       ///< n_eff of the best fit's residual
  double best_misfit = 0.0;             ///< ‖Y − Y(ẑ)‖², the scale of the likelihood
  double temperature = kDefaultPosteriorTemperature;  ///< T of the tempered likelihood
  double acceptance = 0.0;
  long samples = 0;
  /// P(infarct) through a recalibration map fitted on held-out studies (recalibration.hpp);
  /// empty without one.
  Eigen::VectorXd calibrated_probability;
  std::string calibration;  ///< where that map came from ("" without one)
};

/// @brief P(infarct) of a latent search that evaluated f at @p points (n × d, in the box
///        [−4, 4]^d) with values @p values, the best of which left the residual
///        @p best_residual (T × L): a GP fitted to (points, values) stands in for f, the
///        posterior log p(z | Y) = (n_eff / 2T) μ(z) / |f_best| − ‖z‖²/2 inside the box (−∞
///        outside, where the surrogate knows nothing) is sampled from the best point, and each
///        sample is decoded by @p decode (rows of z → N × rows θ). InputError on bad input.
LatentUncertainty latent_uncertainty(const MatrixRM& points, const Eigen::VectorXd& values,
                                     const MatrixRM& best_residual,
                                     const std::function<MatrixRM(const MatrixRM&)>& decode,
                                     const LatentUncertaintyOptions& options = {});

}  // namespace cardiobo
