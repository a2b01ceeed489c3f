#pragma once
/// @file io/recalibration_file.hpp
/// @brief The file of `cardiobo calibrate` (cardiobo.recalibration, docs/file-formats.md): an
///        isotonic map of P(infarct) and where it was fitted. Written to a temporary and renamed.

#include <limits>
#include <string>
#include <vector>

#include "cardiobo/inference/recalibration.hpp"

namespace cardiobo {

constexpr const char* kRecalibrationSchema = "cardiobo.recalibration";
constexpr long kRecalibrationSchemaVersion = 1;

/// @brief A map and what it was fitted on.
struct RecalibrationFile {
  RecalibrationMap map;
  std::string method;                ///< the study method whose P it maps
  std::string method_options;        ///< that method's options as the study recorded them
  std::vector<std::string> studies;  ///< the study folders it was fitted on
  /// T of the posteriors it was fitted on (LatentUncertaintyOptions::temperature); NaN for a map
  /// of FS's or FH's point estimates.
  double temperature = std::numeric_limits<double>::quiet_NaN();
  long cases = 0;
  long nodes = 0;
};

void write_recalibration(const std::string& path, const RecalibrationFile& recalibration);
/// @brief FileError "<path>: <field>: problem" for another schema, missing fields or a map that
///        is not a non-decreasing map of probabilities (check_recalibration_map).
RecalibrationFile read_recalibration(const std::string& path);

}  // namespace cardiobo
