#pragma once
// The P(infarct) group of an estimate file and of a study's run file (docs/file-formats.md,
// "uncertainty"): one layout, written and read here for both.

#include <string>

#include "cardiobo/inference/latent_posterior.hpp"
#include "cardiobo/io/hdf5.hpp"

namespace cardiobo {

/// @brief Writes @p u as the group @p group ("/uncertainty" or a run's ".../uncertainty").
void write_uncertainty_group(h5::File& file, const std::string& group, const LatentUncertainty& u);

/// @brief The group @p group of @p nodes probabilities; FileError "<file>: <dataset>: ..." on
///        another length or a missing attribute.
LatentUncertainty read_uncertainty_group(const h5::File& file, const std::string& group, long nodes);

}  // namespace cardiobo
