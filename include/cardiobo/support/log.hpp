#pragma once
/// @file support/log.hpp
/// @brief The one logger: spdlog to the console on rank 0 (warnings and errors on every rank).

#include <string>

namespace cardiobo {

/// @brief Verbosity chosen by --verbose / --quiet.
enum class Verbosity { Quiet, Normal, Verbose };

/// @brief Configures spdlog's default logger for this process.
void configure_logging(Verbosity verbosity, int rank);

/// @brief Whether debug messages are shown (--verbose), for sources that do not include spdlog
/// (the CUDA ones, which nvcc compiles).
bool debug_logging();

/// @brief Logs @p message at debug level through the default logger.
void log_debug(const std::string& message);

}  // namespace cardiobo
