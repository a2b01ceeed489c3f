#pragma once
/// @file io/estimate_file.hpp
/// @brief The files of `cardiobo estimate` (docs/file-formats.md): the result (cardiobo.estimate,
///        + XDMF) and the checkpoint written after every BO iteration
///        (cardiobo.estimate-checkpoint), which holds the BayesOptState and the options and input
///        identities a resumed run must repeat (docs/estimate.md: a killed run resumes where it
///        stopped and reaches the same result).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"

namespace cardiobo {

constexpr const char* kEstimateSchema = "cardiobo.estimate";
constexpr const char* kEstimateCheckpointSchema = "cardiobo.estimate-checkpoint";
constexpr std::int64_t kEstimateSchemaVersion = 1;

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

/// @brief Writes the result and "<stem>.xdmf" beside it (the estimate, its Otsu mask and the truth
///        on the heart nodes), both atomically.
void write_estimate(const std::string& path, const Geometry& geometry, const EstimateResult& result);

}  // namespace cardiobo
