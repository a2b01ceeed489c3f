#pragma once
/// @file log.hpp
/// @brief The one logger: spdlog to the console on rank 0 (warnings and errors on every rank).

namespace cardiobo {

/// @brief Verbosity chosen by --verbose / --quiet.
enum class Verbosity { Quiet, Normal, Verbose };

/// @brief Configures spdlog's default logger for this process.
void configure_logging(Verbosity verbosity, int rank);

}  // namespace cardiobo
