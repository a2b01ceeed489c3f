#pragma once
/// @file study/study_runner.hpp
/// @brief The study runner (docs/study.md): every case × method of a study run at once through
///        the estimation driver (run_estimations), which simulates the fields they ask for
///        together, one ensemble run per heart. The caller loads the hearts and VAEs and gives a
///        store for the runs (io/study_file.hpp's StudyRunFolder keeps them as files); the
///        runner expands and checks the cases, simulates each case's measured ECG, skips the
///        finished runs, replays the checkpointed ones, checkpoints the others as they go and
///        adds the posterior of every finished latent search.

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/learning/latent_prior.hpp"
#include "cardiobo/study/study.hpp"
#include "cardiobo/learning/vae.hpp"

namespace cardiobo {

/// @brief A discretisation of a study heart with its simulator.
struct StudySimulatedHeart {
  Geometry geometry;
  std::unique_ptr<EnsembleSimulator> simulator;
  long samples = 0, leads = 0;  ///< of the ECG a run records
};

/// @brief One of a study heart's VAEs: its state, the priors of a finished training, its engine.
struct StudyVae {
  VaeState state;
  std::optional<VaePriors> priors;  ///< std::nullopt: a training checkpoint
  std::unique_ptr<VaeEngine> engine;
};

/// @brief A study heart with what its methods need, as the caller loaded it.
struct StudyHeartInputs {
  StudyHeart spec;
  StudySimulatedHeart model;                      ///< the heart the estimations use
  std::optional<StudySimulatedHeart> measured_on; ///< the finer discretisation (StudyHeart::measure_on)
  std::map<std::string, StudyVae> vaes;           ///< by name, "default" first
};

/// @brief Where a study keeps its runs: finished ones, and checkpoints of unfinished ones.
class StudyRunStore {
 public:
  virtual ~StudyRunStore() = default;
  virtual std::optional<StudyRun> finished(const std::string& case_id, const std::string& method) = 0;
  virtual std::optional<StudyRun> checkpoint(const std::string& case_id, const std::string& method) = 0;
  virtual void save_checkpoint(const StudyRun& run) = 0;
  /// @brief Keeps @p run (run.finished) and drops its checkpoint.
  virtual void save_finished(const StudyRun& run) = 0;
  /// @brief The run's place, for messages (a file path).
  virtual std::string where(const std::string& case_id, const std::string& method, bool checkpoint) const = 0;
};

struct StudyRunOptions {
  double checkpoint_interval_s = 10.0;  ///< seconds between a run's checkpoints
  long max_fields_per_run = -1;         ///< ensemble size cap; -1: the study's
};

/// @brief Runs this rank's share of @p study (every comm.size()-th case, so each rank gets a share
///        of every heart) and keeps each run in @p store. Every check comes before any simulation:
///        the cases against the hearts, the VAEs' priors, measure_on's sampling; a kept run whose
///        method options or inputs (the checksums of its measured ECG and VAE) differ from the
///        study's now is an InputError naming it. Returns, on the root rank after every rank has
///        finished, every run of the study in case × method order; on the other ranks, nothing.
std::vector<StudyRun> run_study(const StudyConfig& study, std::vector<StudyHeartInputs>& hearts, StudyRunStore& store,
                                const Communicator& comm, const StudyRunOptions& options = {});

}  // namespace cardiobo
