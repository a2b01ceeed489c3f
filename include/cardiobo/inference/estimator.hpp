#pragma once
/// @file inference/estimator.hpp
/// @brief Estimation methods as ask/tell machines (docs/study.md): an estimator asks for a batch of
///        θ fields to be simulated and is told f = −‖Y_meas − Y(θ)‖²_F of each. Three methods share
///        the interface: BO-VAE (the paper's §3, BO in a VAE's latent space), FS (one θ per AHA
///        segment, NLopt's BOBYQA) and FH (the fixed multi-scale hierarchy of Dhamala et al., IEEE
///        TMI 2017: coarse-to-fine BO over the partitions of an average-linkage tree). The driver
///        (run_estimations) runs many estimators at once and simulates the fields they ask for
///        together, one ensemble run per heart, so the device is full even when each asks for one
///        field. Every estimator is a deterministic function of the values it is told, so a
///        checkpoint is the record of its told values, and a killed run resumes by replaying them
///        (a BO estimator taking its recorded proposals rather than fitting its GPs again).

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/geometry/cluster_tree.hpp"
#include "cardiobo/inference/composite_model.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/support/types.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo {

/// @brief What an estimator asks for: its own parameters of each point (z for BO-VAE, segment θ for
///        FS, partition θ for FH) and the θ fields to simulate.
struct EstimatorRequest {
  MatrixRM parameters;  ///< q × p, p the method's dimension at this stage
  MatrixRM theta;       ///< N × q; 0 columns: the estimator has finished
  long stage = 0;       ///< BO iteration (BO-VAE), 0 (FS), hierarchy level (FH)
  long fields() const { return theta.cols(); }
};

/// @brief One partition's fate at one level of FH (the tree's progress, recorded in the output).
struct HierarchyDecision {
  long level = 0;
  long partition = 0;  ///< the cluster-tree node
  long nodes = 0;      ///< heart nodes under it
  double theta = 0.0;  ///< its estimate at this level
  bool split = false;  ///< heterogeneous and split into its children at the next level
};

/// @brief Everything an estimator has done, for the result files and the metrics.
struct EstimatorReport {
  std::string method;       ///< "bo-vae", "fs", "fh"
  std::string stop_reason;  ///< why it finished ("budget", NLopt's reason, "tree resolved", ...)
  long budget = 0;
  Eigen::VectorXd values;             ///< f per evaluation, in evaluation order
  std::vector<long> stage;            ///< EstimatorRequest::stage per evaluation
  std::vector<double> parameters;     ///< every evaluation's parameters, concatenated
  std::vector<long> parameter_count;  ///< p of each evaluation
  long best_index = -1;
  double best_value = 0.0;
  Eigen::VectorXd best_theta;  ///< N, the θ simulated for the best evaluation
  std::vector<HierarchyDecision> hierarchy;  ///< FH only
  /// BO methods (BO-VAE, FH): the iteration of its BO run that proposed each evaluation, and that
  /// proposal's GP hyperparameters (p + 2 values each, NaN for an initial design), concatenated.
  /// A resumed run takes these proposals instead of fitting its GPs again. Empty for FS.
  std::vector<long> proposal_iteration;
  std::vector<double> proposal_hyperparameters;
  long evaluations() const { return values.size(); }
};

class Estimator {
 public:
  virtual ~Estimator() = default;
  /// @brief The next fields to simulate (0 columns when finished). Not called twice without a tell().
  virtual EstimatorRequest ask() = 0;
  /// @brief Does the part of the next ask() that touches nothing shared (a BO proposal: GP fit and
  ///        acquisition), so that the driver can run it for many estimators at once on the host's
  ///        threads. ask() does it itself when it was not done.
  virtual void prepare_ask() {}
  /// @brief f of each field of the last ask, in order. InputError on a size mismatch or non-finite f.
  virtual void tell(const Eigen::VectorXd& values) = 0;
  virtual const EstimatorReport& report() const = 0;
  /// @brief Whether tell() needs the simulated ECGs as well (tell_outputs comes first). The driver
  ///        never answers such an estimator from a checkpoint's values: it simulates its points
  ///        again, since the checkpoint holds no ECGs.
  virtual bool wants_outputs() const { return false; }
  /// @brief The ECG (T × L, mV) of each field of the last ask, in order; just before tell().
  virtual void tell_outputs(const std::vector<MatrixRM>& ecgs) { (void)ecgs; }
  /// @brief The report of an earlier, interrupted run of this estimator with the same options and
  ///        inputs (a checkpoint's), which the driver is about to replay. A BO estimator takes the
  ///        proposals it records instead of computing them again: the GP fits and acquisition, not
  ///        the simulations the replay skips anyway, are most of a resumed FH's cost. The driver
  ///        still checks every asked point against the record. Keeps a reference to @p record.
  virtual void resume_from(const EstimatorReport& record) { (void)record; }
  bool finished() const { return finished_; }

 protected:
  /// @brief Appends the evaluations of @p request with @p values to @p report and keeps the best θ.
  static void record(EstimatorReport& report, const EstimatorRequest& request, const Eigen::VectorXd& values);
  bool finished_ = false;
};

/// @brief How θ is read from the decoder's x̂ ∈ [0, 1]. The paper's mean, θ = θ_h + x̂ (θ_i − θ_h),
///        turns the decoder's doubt at an infarct's edge into a band of intermediate θ whose ECG
///        no scar of the training set's two levels has; binary gives θ_i where x̂ ≥ threshold and
///        θ_h elsewhere, the two levels of the masks the VAE learnt (docs/estimate.md).
struct ThetaDecoding {
  bool binary = false;
  double threshold = 0.5;  ///< of x̂, when binary
};

/// @brief "mean" or "binary@0.5" (the threshold's shortest exact text): for a run's options and
///        messages.
std::string to_string(const ThetaDecoding& decoding);
/// @brief The decoding of to_string's text; InputError for any other.
ThetaDecoding parse_theta_decoding(const std::string& text);

/// @brief θ(z) of the rows of @p z: by @p decoding from the decoder mean, mapped back by the VAE's
///        normalisation and clamped into [0, 1], the range the simulator accepts (N × rows).
MatrixRM decode_theta(VaeEngine& decoder, const VaeNormalisation& normalisation, const MatrixRM& z,
                      const ThetaDecoding& decoding = {});

/// @brief BO-VAE: BO in the latent space with the settings @p bo (make_estimate_bayes_opt_options),
///        θ(z) decoded per batch; to @p bo.budget evaluations. Keeps a reference to @p decoder.
std::unique_ptr<Estimator> make_latent_bo_estimator(VaeEngine& decoder, const VaeNormalisation& normalisation,
                                                    const BayesOptOptions& bo, const ThetaDecoding& decoding = {});

/// @brief BO-VAE with a composite objective (composite_model.hpp; Astudillo & Frazier 2019): the
///        design of @p bo, then per iteration one point, the maximiser of the misfit's EI under a
///        PCA-GP model of the simulated ECGs; the target is @p measured (T × L). q = 1.
std::unique_ptr<Estimator> make_composite_latent_estimator(VaeEngine& decoder, const VaeNormalisation& normalisation,
                                                           const BayesOptOptions& bo, const MatrixRM& measured,
                                                           const CompositeModelOptions& model);

/// @brief FS: one θ per AHA segment present on the heart, in [θ_healthy, θ_infarct].
struct SegmentSearchOptions {
  long budget = 1000;         ///< evaluations at most (NLopt maxeval)
  double initial_step = 0.1;  ///< BOBYQA's initial trust-region radius in θ
  double x_tolerance = 1e-3;  ///< stop when a step changes every θ by less (NLopt xtol_abs)
  double f_tolerance = 1e-8;  ///< stop when a step changes f by less, relatively (NLopt ftol_rel)
  /// Empty: FS, the segments' θ from the healthy start. Else the refinement stage: one offset per
  /// segment in ±(θ_infarct − θ_healthy) added to this field (N values) from zero, each node
  /// clamped to [min(θ_healthy, anchor), max(θ_infarct, anchor)], so the first point is the anchor.
  Eigen::VectorXd anchor;
  /// With an anchor only: the refinement's directions (N × p) in place of the segments' indicators,
  /// θ = clamp(anchor + basis · x) with x ∈ ±(θ_infarct − θ_healthy)^p from zero — smooth bumps
  /// (smooth_basis.hpp) move an edge wherever it lies, not only along segment borders. Empty: the segments.
  MatrixRM basis;
};
/// @brief Powell's BOBYQA (NLopt LN_BOBYQA) from the healthy start (or the anchor); its evaluations
///        are asked one at a time. InputError when the heart has fewer than two segments, a basis
///        comes without an anchor or has another node count, or the budget is below 2p + 1.
std::unique_ptr<Estimator> make_segment_estimator(const Heart& heart, const SegmentSearchOptions& options);

/// @brief Two estimators one after the other: @p first to its end, then the estimator that
///        @p make_second builds from @p first's report (a refinement anchored on its best θ). One
///        report: the evaluations of both in order (the second's stages after the first's), the
///        best of all, the stop reasons of both; its budget is the first's plus @p second_budget.
std::unique_ptr<Estimator> make_two_stage_estimator(
    std::unique_ptr<Estimator> first, long second_budget,
    std::function<std::unique_ptr<Estimator>(const EstimatorReport&)> make_second);

/// @brief FH's settings (the defaults are docs/study.md's).
struct HierarchySearchOptions {
  long budget = 2000;                  ///< evaluations in all
  long initial_partitions = 8;         ///< level 0: the tree cut into this many clusters
  long evaluations_per_partition = 15; ///< a level's BO budget: this × its active partitions
  long max_active = 8;                 ///< BO dimension cap: more heterogeneous partitions wait, largest split first
  long min_partition_nodes = 8;        ///< a partition this small is never split
  /// A partition whose estimate lies within this fraction of [θ_healthy, θ_infarct] of the healthy
  /// level is homogeneous and stops; any other splits into its children.
  double homogeneous_margin = 0.1;
  /// Whether a partition near the infarct level stops too (the seed authors' rule). Off by
  /// default: the ECG sees whether tissue is blocked, so a partition that holds any infarct fits
  /// best near θ_infarct (docs/study.md) and would stop far coarser than its infarct.
  bool stop_at_infarct = false;
  long batch_size = 1;                 ///< q per BO iteration
  std::uint64_t seed = 1;
};
/// @brief FH on the average-linkage tree @p tree of @p heart's nodes: the tree's cut into
///        options.initial_partitions clusters first (undoing its last merges), a BO per level
///        over the active partitions (EI; its design: the current estimate and that estimate
///        with one partition at a time at either level) with the others held at their
///        estimates, then split the heterogeneous ones. Keeps a copy of the tree.
std::unique_ptr<Estimator> make_hierarchy_estimator(const Heart& heart, ClusterTree tree,
                                                    const HierarchySearchOptions& options);

/// @brief −‖Y_meas − Y‖²_F of field @p field of @p result against @p measured (T × L), in double.
///        InputError when the sampling differs.
double ecg_misfit(const MatrixRM& measured, const SimulationResult& result, long field);

/// @brief One estimation the driver runs.
struct EstimationTask {
  Estimator* estimator = nullptr;
  EnsembleSimulator* simulator = nullptr;  ///< of its heart; tasks sharing it are simulated together
  const MatrixRM* measured = nullptr;      ///< T × L, mV
  /// The report of a checkpoint: its values are told without simulating (the estimator must ask
  /// for the same parameters again, bit for bit, or the driver throws), and its proposals are
  /// handed to the estimator (Estimator::resume_from). Empty: a fresh start.
  EstimatorReport replay;
  /// Wall seconds spent for this task, accumulated by the driver: its asks and tells, and its
  /// share (by fields) of the ensemble runs it took part in.
  double seconds = 0.0;
  /// The same seconds by stage: its share of the proposals prepared side by side (prepare_ask),
  /// its asks (for BO-VAE: decoding θ(z)), its share of the ensemble runs and the misfits, its tells.
  double propose_s = 0.0, ask_s = 0.0, simulation_s = 0.0, tell_s = 0.0;
};

/// @brief Called after each tell of simulated values with the task's index and the request they
///        answered (a study checkpoints the task; `estimate` also summarises the θ it simulated).
///        Not called for the values a replay tells.
using TaskObserver = std::function<void(long task, const EstimatorRequest& request)>;

/// @brief How run_estimations groups fields.
struct EstimationRunOptions {
  long max_fields_per_run = 0;  ///< ensemble size cap (0: every pending field of a simulator)
};

/// @brief Runs every task to its end, in rounds: every unfinished estimator prepares its ask (in
///        parallel over the OpenMP threads; each estimator's proposal is a pure function of its
///        own state, so the results do not depend on the thread count) and is asked; replayed
///        answers are told at once; the other fields are simulated together, one ensemble run per
///        simulator of at most options.max_fields_per_run fields, and each estimator is told its
///        values. A progress line with rate and ETA over the tasks' budgets.
void run_estimations(std::vector<EstimationTask>& tasks, const EstimationRunOptions& options = {},
                     const TaskObserver& after_tell = {});

}  // namespace cardiobo
