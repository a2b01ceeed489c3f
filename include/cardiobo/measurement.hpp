#pragma once
/// @file measurement.hpp
/// @brief A body-surface ECG measurement (schema cardiobo.ecg): what `cardiobo estimate` fits, and
///        what `cardiobo synth` makes from a simulation with white noise at a given SNR
///        (DESIGN.md §2.4: σ² = mean(Y²)/10^(SNR/10)).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/heart_identity.hpp"
#include "cardiobo/types.hpp"

namespace cardiobo {

constexpr const char* kMeasurementSchema = "cardiobo.ecg";

/// @brief T samples × L electrodes in mV, the sampling instants, and what is known about it.
struct Measurement {
  MatrixRM ecg;                       ///< T × L, mV
  std::vector<double> times_ms;       ///< T, the first at 0
  std::vector<std::string> electrode_names;
  HeartIdentity heart;                ///< the heart it was measured (synthesised) on
  std::optional<double> snr_db;       ///< synthetic: the noise level it was made with
  std::optional<Eigen::VectorXd> truth_theta;  ///< synthetic: the θ it was simulated from
};

/// @brief White Gaussian noise at @p snr_db relative to the mean square of @p clean
///        (σ² = mean(Y²)/10^(SNR/10)), from a generator seeded with @p seed; returns σ in mV.
double add_measurement_noise(MatrixRM& ecg, double snr_db, std::uint64_t seed);

/// @brief Writes @p measurement atomically.
void write_measurement(const std::string& path, const Measurement& measurement, const std::string& config_yaml,
                       std::uint64_t seed);

/// @brief Reads a measurement; FileError naming the file and dataset for a wrong schema, a
///        mismatch of shapes, or a non-finite value.
Measurement read_measurement(const std::string& path);

}  // namespace cardiobo
