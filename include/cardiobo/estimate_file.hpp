#pragma once
/// @file estimate_file.hpp
/// @brief The files of `cardiobo estimate` (docs/file-formats.md): the result (cardiobo.estimate,
///        + XDMF) and the checkpoint written after every BO iteration
///        (cardiobo.estimate-checkpoint), which holds the BayesOptState and the options and input
///        identities a resumed run must repeat (DESIGN.md §2.7: "a killed run resumes where it
///        stopped and reaches the same result").

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/bayes_opt.hpp"
#include "cardiobo/estimate.hpp"
#include "cardiobo/geometry.hpp"
#include "cardiobo/heart_identity.hpp"

namespace cardiobo {

constexpr const char* kEstimateSchema = "cardiobo.estimate";
constexpr const char* kEstimateCheckpointSchema = "cardiobo.estimate-checkpoint";
constexpr std::int64_t kEstimateSchemaVersion = 1;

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

/// @brief A checkpoint: the BO state, the per-evaluation θ summaries and times so far.
struct EstimateCheckpoint {
  EstimateOptions options;  ///< the budget is the one of the run that wrote it
  EstimateInputs inputs;
  BayesOptState state;
  std::vector<ThetaSummary> summaries;  ///< one per evaluation
  EstimateTimes times;
};

/// @brief Writes @p checkpoint atomically (an earlier checkpoint survives any failure).
void write_estimate_checkpoint(const std::string& path, const EstimateCheckpoint& checkpoint);

/// @brief Reads a checkpoint; FileError "<path>: <field>: problem" for another schema, a missing
///        field or inconsistent sizes. Never modifies the file.
EstimateCheckpoint read_estimate_checkpoint(const std::string& path);

/// @brief InputError "<path>: <field>: checkpoint made with A, this run has B" unless @p found was
///        made with the options (the budget aside: a resumed run may extend it, but not below the
///        evaluations done) and inputs of this run.
void require_same_estimation(const std::string& path, const EstimateCheckpoint& found, const EstimateOptions& options,
                             const EstimateInputs& inputs);

/// @brief Everything in a result file.
struct EstimateResult {
  EstimateOptions options;
  long initial_points = 0;  ///< n0 actually used
  EstimateInputs inputs;
  BayesOptState state;
  std::vector<ThetaSummary> summaries;
  Eigen::VectorXd best_z;
  double best_value = 0.0;
  Eigen::VectorXd best_theta;             ///< N, θ(best z)
  std::optional<Eigen::VectorXd> truth;   ///< N, when known
  std::optional<EstimateMetrics> metrics;  ///< when the truth is known
  EstimateTimes times;
  int ranks = 1;
  std::string simulator, decoder;  ///< the backends' descriptions
};

/// @brief Writes the result and "<stem>.xdmf" beside it (the estimate, its Otsu mask and the truth
///        on the heart nodes), both atomically.
void write_estimate(const std::string& path, const Geometry& geometry, const EstimateResult& result);

}  // namespace cardiobo
