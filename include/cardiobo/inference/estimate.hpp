#pragma once
/// @file inference/estimate.hpp
/// @brief BO-VAE estimation (docs/estimate.md; the paper's §3) of `cardiobo estimate`: the objective
///        f(z) = −‖Y_meas − Y(θ(z))‖²_F with θ(z) the VAE decoder mean mapped back to θ; the BO
///        settings built from the VAE's priors; the run as one task of the estimation driver
///        (estimator.hpp), its batch spread over MPI ranks by a rank-shared simulator; its
///        checkpoint and result; and the metrics against a known θ (RMSE and Dice, the paper's §4).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/inference/acquisition.hpp"
#include "cardiobo/forward/backend.hpp"
#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/inference/latent_posterior.hpp"
#include "cardiobo/support/hash.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/learning/latent_prior.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "cardiobo/inference/metrics.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo {

/// @brief The latent search box (docs/estimate.md): [−4, 4]^d, ±4 standard deviations of the VAE's
///        N(0, I) prior.
constexpr double kLatentBoxHalfWidth = 4.0;

/// @brief The estimation settings a user chooses (and a resumed run must repeat, budget aside).
struct EstimateOptions {
  AcquisitionKind acquisition = AcquisitionKind::EiPost1;
  long budget = 105;         ///< evaluations in all, the initial design included (paper: ~105)
  long initial_points = 0;   ///< n0; 0: default_initial_points(d)
  long batch_size = 1;       ///< q proposals per iteration (Kriging believer)
  std::uint64_t seed = 1;
  /// The GP's hyperparameter fit (BayesOptOptions): a multi-start fit every this many iterations
  /// (1: after every observation), with this many quasi-random starts, and σ_n²'s floor.
  long gp_refit_every = 5;
  long gp_random_starts = 4;
  double gp_noise_min = 1e-6;
  ThetaDecoding decoding;    ///< θ from the decoder: the paper's mean, or binary (estimator.hpp)
};

/// @brief n0 by latent dimension: 5 for d ≤ 2, else 10 (the seed authors' 5/10 for d = 2/3;
///        the issue asks 10 for d = 5 as well).
long default_initial_points(long dimension);

/// @brief The BayesOptOptions of an estimation in d = @p dimension: the box [−4, 4]^d, the initial
///        design drawn from the Post-1 prior (prior_sampler), and the acquisition's prior from
///        @p priors (N(0, I) for ei-iso, Post-1, Post-K). Throws InputError when the priors'
///        dimension is not @p dimension or the options are inconsistent (e.g. budget < n0).
BayesOptOptions make_estimate_bayes_opt_options(const EstimateOptions& options, const VaePriors& priors,
                                                long dimension);

/// @brief InputError "<path>: <field>: ..." unless the measurement has the simulation's lead count
///        (/ecg columns), sample count and sampling instants (/times_ms, to 1e-6 ms), where
///        @p sample_times_ms are the simulation's instants in ms.
void check_measurement_sampling(const Measurement& measurement, const std::string& path, long leads,
                                const std::vector<double>& sample_times_ms);


/// @brief What an estimation ran on: a resumed run must see the same inputs.
struct EstimateInputs {
  std::string heart_file, vae_file, ecg_file, truth_file;  ///< as given (provenance; paths may move)
  HeartIdentity heart;
  std::uint64_t vae_checksum = 0;          ///< FNV-1a 64 of the float32 decoder/encoder parameters
  std::uint64_t measurement_checksum = 0;  ///< FNV-1a 64 of the T × L float64 ECG
  std::string forward_config_yaml;         ///< the resolved forward-model config
  long latent_dimension = 0;
};

/// @brief Wall time by stage, in seconds (accumulated over resumed runs).
struct EstimateTimes {
  double simulation_s = 0.0;  ///< ensemble runs and misfits, as seen from rank 0
  double decode_s = 0.0;      ///< VAE decoding on rank 0
  double propose_s = 0.0;     ///< GP fits and acquisition maximisation (propose)
  double io_s = 0.0;          ///< checkpoints and the result file
  double total_s = 0.0;
};

/// @brief A checkpoint: the BO state, the per-evaluation θ summaries, the θ simulated for the best
///        point so far and the times so far.
struct EstimateCheckpoint {
  EstimateOptions options;  ///< the budget is the one of the run that wrote it
  EstimateInputs inputs;
  BayesOptState state;
  std::vector<ThetaSummary> summaries;  ///< one per evaluation
  Eigen::VectorXd best_theta;           ///< N, the θ whose ECG gave state's best value
  EstimateTimes times;
};

/// @brief Everything in a result file.
struct EstimateResult {
  EstimateOptions options;
  long initial_points = 0;  ///< n0 actually used
  EstimateInputs inputs;
  BayesOptState state;
  std::vector<ThetaSummary> summaries;
  Eigen::VectorXd best_z;
  double best_value = 0.0;
  Eigen::VectorXd best_theta;             ///< N, the θ simulated for best_z (not decoded again)
  std::optional<Eigen::VectorXd> truth;   ///< N, when known
  std::optional<EstimateMetrics> metrics;  ///< when the truth is known
  std::optional<LatentUncertainty> uncertainty;  ///< P(infarct) (latent_posterior.hpp), unless turned off
  EstimateTimes times;
  int ranks = 1;
  std::string simulator, decoder;  ///< the backends' descriptions
};


// ---- the estimation driver ----------------------------------------------------------------------

/// @brief Receives the state after every iteration (the CLI writes it to <output>.checkpoint.h5).
using CheckpointSink = std::function<void(const EstimateCheckpoint&)>;

/// @brief What an estimation is asked to do: the options, the BO settings built from them
///        (make_estimate_bayes_opt_options), the identities of its inputs, and θ to compare with.
struct EstimationPlan {
  EstimateOptions options;
  BayesOptOptions bo;
  EstimateInputs inputs;
  std::optional<Eigen::VectorXd> truth;
};

/// @brief BO-VAE to the budget (the paper's §3) as the one task of the estimation driver
///        (run_estimations, estimator.hpp): make_latent_bo_estimator with plan.bo over @p decoder,
///        its fields simulated by @p simulator against @p measured (T × L) — under MPI a rank-shared
///        simulator (forward/rank_shared_simulator.hpp), every rank running this with the same
///        inputs — until plan.options.budget evaluations, with a progress line. A run continued from
///        @p resume replays its evaluations (the recorded points must come again bit for bit, their
///        values are told without simulating, the GPs are not fitted again) and so ends with the
///        bits of an uninterrupted run. @p checkpoint gets the state after every simulated batch.
///        Returns the result with the θ simulated for the best point and, when plan.truth is set,
///        the metrics; result.ranks, simulator and decoder are the caller's to fill. Times:
///        simulation, decoding, proposal and the checkpoints' I/O, total_s including the resumed
///        runs'.
EstimateResult run_estimation(const EstimationPlan& plan, VaeEngine& decoder, const VaeNormalisation& normalisation,
                              EnsembleSimulator& simulator, const MatrixRM& measured,
                              const std::optional<EstimateCheckpoint>& resume, const CheckpointSink& checkpoint);

/// @brief The BO state of a BO-VAE run in d = @p dimension from its report: the points, values,
///        the iteration that proposed each and the GP hyperparameters of every iteration (NaN for
///        the initial design). InputError when the report is not of a d-dimensional BO run.
BayesOptState bayes_opt_state_of(const EstimatorReport& report, long dimension);

/// @brief The inverse: a BO-VAE run's report as a replay needs it (values, points, stages,
///        proposals) from a checkpoint's BO state.
EstimatorReport bayes_opt_report_of(const BayesOptState& state, long budget);

}  // namespace cardiobo
