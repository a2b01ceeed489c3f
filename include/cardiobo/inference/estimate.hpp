#pragma once
/// @file inference/estimate.hpp
/// @brief BO-VAE estimation (docs/estimate.md; the paper's §3): the objective
///        f(z) = −‖Y_meas − Y(θ(z))‖²_F with θ(z) the VAE decoder mean mapped back to θ, evaluated
///        for a batch of latent points as one ensemble run; the BO settings built from the VAE's
///        priors; the batch spread over MPI ranks; and the metrics against a known θ
///        (RMSE and Dice, the paper's §4). docs/estimate.md describes the command that uses it.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/inference/acquisition.hpp"
#include "cardiobo/forward/backend.hpp"
#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/support/comm.hpp"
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


/// @brief What one evaluation gives: f and the summary of θ(z).
struct LatentEvaluation {
  double value = 0.0;
  ThetaSummary theta;
};

/// @brief Seconds spent inside the objective, by stage.
struct ObjectiveTimes {
  double decode_s = 0.0;
  double simulation_s = 0.0;  ///< the ensemble run plus the misfit
};

/// @brief f(z) = −‖Y_meas − Y(θ(z))‖²_F (docs/estimate.md) on one process: decodes the rows of z with
///        the VAE engine, maps x̂ to θ by the VAE's normalisation (θ clamped into [0, 1], the range
///        the simulator accepts), simulates all of them as one ensemble run and returns one value
///        per row. Keeps references to the engine and simulator, which must outlive it.
class LatentObjective {
 public:
  /// @brief @p measured_ecg is T × L in mV, the simulator's sampling (check_measurement_sampling).
  LatentObjective(VaeEngine& decoder, VaeNormalisation normalisation, EnsembleSimulator& simulator,
                  MatrixRM measured_ecg);

  /// @brief θ(z) of the rows of @p z: N × rows.
  MatrixRM decode(const MatrixRM& z);
  /// @brief f and the θ summary of rows [first, first + count) of the batch @p z (count 0: no
  ///        run). The whole batch is decoded — cheap next to a simulation — because the decoder's
  ///        float32 GEMMs round differently for another number of rows, and θ(z) must not depend on
  ///        how the batch was split over ranks.
  std::vector<LatentEvaluation> evaluate(const MatrixRM& z, long first, long count);
  /// @brief θ of every row of the last batch evaluate() was given (N × rows; every rank decodes
  ///        the whole batch), as simulated.
  const MatrixRM& last_batch_theta() const { return last_batch_theta_; }
  /// @brief −‖Y_meas − Y‖²_F of field @p field of @p result, accumulated in double.
  double misfit(const SimulationResult& result, long field) const;

  const ObjectiveTimes& times() const { return times_; }
  const MatrixRM& measured() const { return measured_; }  ///< T × L
  long samples() const { return measured_.rows(); }  ///< T
  long leads() const { return measured_.cols(); }    ///< L

 private:
  VaeEngine& decoder_;
  VaeNormalisation normalisation_;
  EnsembleSimulator& simulator_;
  MatrixRM measured_;
  ObjectiveTimes times_;
  MatrixRM last_batch_theta_;
};

/// @brief Rows [first, first + count) of a batch of @p rows that rank @p rank of @p ranks evaluates:
///        a balanced contiguous split in rank order, so that the gather returns point order.
struct BatchShare {
  long first = 0, count = 0;
};
BatchShare batch_share(long rows, int ranks, int rank);

/// @brief Evaluates a batch across the ranks of @p comm (docs/estimate.md, "MPI": evaluated in parallel by
///        the ensemble simulator and by MPI ranks). Rank 0 calls evaluate(), which broadcasts the
///        points, evaluates its own share with @p local and gathers the others'; every other rank
///        calls serve(), which answers batches until rank 0 calls stop(). In one process evaluate()
///        calls @p local on the whole batch. A rank whose share throws prints its error and the
///        batch fails on rank 0 with an Error naming the rank.
class DistributedObjective {
 public:
  /// @brief Evaluates rows [first, first + count) of the batch.
  using Local = std::function<std::vector<LatentEvaluation>(const MatrixRM& points, long first, long count)>;
  DistributedObjective(Communicator comm, Local local);

  std::vector<LatentEvaluation> evaluate(const MatrixRM& points);  ///< rank 0
  void serve();                                                    ///< ranks ≥ 1
  void stop();                                                     ///< rank 0; idempotent

 private:
  std::vector<double> evaluate_share(const MatrixRM& points, int rank);
  Communicator comm_;
  Local local_;
  bool stopped_ = false;
};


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

/// @brief One batch as the driver sees it: f and the θ summary per row, and the θ fields that were
///        simulated (N × rows), so that the best point's θ is kept rather than decoded again (the
///        decoder's float32 GEMMs round differently for another number of rows).
struct EvaluatedBatch {
  std::vector<LatentEvaluation> evaluations;
  MatrixRM theta;
  double decode_s = 0.0;  ///< of the batch's wall time, the part spent decoding
};

/// @brief Evaluates the rows of a batch of latent points (rank 0's side of a DistributedObjective,
///        or one process).
using BatchEvaluator = std::function<EvaluatedBatch(const MatrixRM& points)>;

/// @brief The BatchEvaluator of @p distributed, with θ and the decode time from @p local (the
///        objective of this rank, which decodes every batch whole); both must outlive it.
BatchEvaluator distributed_evaluator(DistributedObjective& distributed, LatentObjective& local);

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

/// @brief BO-VAE to the budget (the paper's §3): propose a batch, evaluate it, observe, checkpoint,
///        until plan.options.budget evaluations; a progress line with rate and ETA. Starts from
///        @p resume when given (its state, summaries, best θ and times). Returns the result with
///        the θ simulated for the best point and, when plan.truth is set, the metrics;
///        result.ranks, simulator and decoder are the caller's to fill. Times: simulation,
///        decoding, proposal and the checkpoints' I/O, total_s including the resumed runs'.
EstimateResult run_estimation(const EstimationPlan& plan, const BatchEvaluator& evaluate,
                              const std::optional<EstimateCheckpoint>& resume, const CheckpointSink& checkpoint);

}  // namespace cardiobo
