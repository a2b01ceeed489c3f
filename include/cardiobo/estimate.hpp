#pragma once
/// @file estimate.hpp
/// @brief BO-VAE estimation (DESIGN.md §2.7, the paper's §3): the objective
///        f(z) = −‖Y_meas − Y(θ(z))‖²_F with θ(z) the VAE decoder mean mapped back to θ, evaluated
///        for a batch of latent points as one ensemble run; the BO settings built from the VAE's
///        priors; the batch spread over MPI ranks; and the metrics against a known θ
///        (DESIGN.md §2.9). docs/estimate.md describes the command that uses it.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "cardiobo/acquisition.hpp"
#include "cardiobo/backend.hpp"
#include "cardiobo/bayes_opt.hpp"
#include "cardiobo/comm.hpp"
#include "cardiobo/measurement.hpp"
#include "cardiobo/vae.hpp"
#include "cardiobo/vae_file.hpp"

namespace cardiobo {

/// @brief The latent search box of DESIGN.md §2.7: [−4, 4]^d, ±4 standard deviations of the VAE's
///        N(0, I) prior.
constexpr double kLatentBoxHalfWidth = 4.0;

/// @brief The estimation settings a user chooses (and a resumed run must repeat, budget aside).
struct EstimateOptions {
  AcquisitionKind acquisition = AcquisitionKind::EiPost1;
  long budget = 105;         ///< evaluations in all, the initial design included (paper: ~105)
  long initial_points = 0;   ///< n0; 0: default_initial_points(d)
  long batch_size = 1;       ///< q proposals per iteration (Kriging believer)
  std::uint64_t seed = 1;
};

/// @brief n0 by latent dimension: 5 for d ≤ 2, else 10 (the seed authors' 5/10 for d = 2/3;
///        DESIGN.md §2.7 and the issue ask 10 for d = 5 as well).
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

/// @brief A summary of one θ field: the infarct fraction by Otsu (DESIGN.md §2.9: nodes ≥ the
///        field's own Otsu threshold) and the mean θ.
struct ThetaSummary {
  double infarct_fraction = 0.0;
  double mean_theta = 0.0;
  double threshold = 0.0;  ///< the Otsu threshold
};
ThetaSummary summarise_theta(const Eigen::VectorXd& theta);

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

/// @brief f(z) = −‖Y_meas − Y(θ(z))‖²_F (DESIGN.md §2.7) on one process: decodes the rows of z with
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
  /// @brief −‖Y_meas − Y‖²_F of field @p field of @p result, accumulated in double.
  double misfit(const SimulationResult& result, long field) const;

  const ObjectiveTimes& times() const { return times_; }
  long samples() const { return measured_.rows(); }  ///< T
  long leads() const { return measured_.cols(); }    ///< L

 private:
  VaeEngine& decoder_;
  VaeNormalisation normalisation_;
  EnsembleSimulator& simulator_;
  MatrixRM measured_;
  ObjectiveTimes times_;
};

/// @brief Rows [first, first + count) of a batch of @p rows that rank @p rank of @p ranks evaluates:
///        a balanced contiguous split in rank order, so that the gather returns point order.
struct BatchShare {
  long first = 0, count = 0;
};
BatchShare batch_share(long rows, int ranks, int rank);

/// @brief Evaluates a batch across the ranks of @p comm (DESIGN.md §2.7: "evaluated in parallel by
///        the ensemble simulator and by MPI ranks"). Rank 0 calls evaluate(), which broadcasts the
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

/// @brief The figures of DESIGN.md §2.9 for an estimate against a known θ.
struct EstimateMetrics {
  double rmse = 0.0;          ///< √(mean over nodes of (θ̂ − θ)²)
  double dice = 0.0;          ///< truth ≥ 0.18 against estimate ≥ its Otsu threshold
  double truth_infarct_fraction = 0.0;
  double estimate_infarct_fraction = 0.0;
  double estimate_threshold = 0.0;  ///< the estimate's Otsu threshold
};

/// @brief The truth threshold of DESIGN.md §2.9: any value between the two tissue levels separates
///        them; 0.18 is the one the paper's authors used.
constexpr double kTruthInfarctThreshold = 0.18;

/// @brief Throws InputError when the lengths differ or are 0.
EstimateMetrics compare_with_truth(const Eigen::VectorXd& estimate, const Eigen::VectorXd& truth);

/// @brief FNV-1a 64 of raw bytes (the hash of heart_identity.hpp), for the input identities a
///        checkpoint records.
std::uint64_t fnv1a64(const void* data, std::size_t bytes);

}  // namespace cardiobo
