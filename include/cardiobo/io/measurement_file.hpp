#pragma once
/// @file io/measurement_file.hpp
/// @brief The measurement file (cardiobo.ecg, docs/file-formats.md) of a Measurement
///        (measurement.hpp).

#include <cstdint>
#include <string>

#include "cardiobo/forward/measurement.hpp"

namespace cardiobo {

constexpr const char* kMeasurementSchema = "cardiobo.ecg";

/// @brief Writes @p measurement atomically.
void write_measurement(const std::string& path, const Measurement& measurement, const std::string& config_yaml,
                       std::uint64_t seed);

/// @brief Reads a measurement; FileError naming the file and dataset for a wrong schema, a
///        mismatch of shapes, or a non-finite value.
Measurement read_measurement(const std::string& path);

}  // namespace cardiobo
