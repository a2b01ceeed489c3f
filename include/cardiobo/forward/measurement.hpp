#pragma once
/// @file forward/measurement.hpp
/// @brief A body-surface ECG measurement (schema cardiobo.ecg): what `cardiobo estimate` fits, and
///        what `cardiobo synth` makes from a simulation with white noise at a given SNR
///        (σ² = mean(Y²)/10^(SNR/10)). Its file: io/measurement_file.hpp.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief T samples × L electrodes in mV, the sampling instants, and what is known about it.
struct Measurement {
  MatrixRM ecg;                       ///< T × L, mV
  std::vector<double> times_ms;       ///< T, the first at 0
  std::vector<std::string> electrode_names;
  MatrixRM ecg12;                     ///< T × 12 standard leads, mV; empty when an electrode they need is missing
  std::vector<std::string> leads12_names;  ///< I … V6 when ecg12 is there
  HeartIdentity heart;                ///< the heart it was measured (synthesised) on
  std::optional<double> snr_db;       ///< synthetic: the noise level it was made with
  std::optional<Eigen::VectorXd> truth_theta;  ///< synthetic: the θ it was simulated from
};

/// @brief White Gaussian noise at @p snr_db relative to the mean square of @p clean
///        (σ² = mean(Y²)/10^(SNR/10)), from a generator seeded with @p seed; returns σ in mV.
double add_measurement_noise(MatrixRM& ecg, double snr_db, std::uint64_t seed);

}  // namespace cardiobo
