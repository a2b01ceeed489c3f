#include "cardiobo/support/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace cardiobo {

void configure_logging(Verbosity verbosity, int rank) {
  auto logger = spdlog::stderr_color_mt("cardiobo");
  logger->set_pattern(rank == 0 ? "[%H:%M:%S] %^%l%$: %v" : "[%H:%M:%S] rank " + std::to_string(rank) + " %^%l%$: %v");
  spdlog::level::level_enum level = spdlog::level::info;
  if (verbosity == Verbosity::Quiet) level = spdlog::level::warn;
  if (verbosity == Verbosity::Verbose) level = spdlog::level::debug;
  // Other ranks speak only when something is wrong, so the console stays readable at scale.
  if (rank != 0 && level < spdlog::level::warn) level = spdlog::level::warn;
  logger->set_level(level);
  spdlog::set_default_logger(logger);
}

bool debug_logging() { return spdlog::should_log(spdlog::level::debug); }

void log_debug(const std::string& message) { spdlog::debug("{}", message); }

}  // namespace cardiobo
