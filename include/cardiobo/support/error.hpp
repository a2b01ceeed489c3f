#pragma once
/// @file support/error.hpp
/// @brief The exception types of cardiobo. Each message names the file, dataset or key at fault,
///        so the CLI can print it as one line and exit non-zero.

#include <stdexcept>
#include <string>

namespace cardiobo {

/// @brief Base of every error cardiobo throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief A configuration value is missing, malformed, unknown or out of range ("file:line: key: problem").
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// @brief A file cannot be read or written, or does not hold what was expected ("file: dataset: problem").
class FileError : public Error {
 public:
  using Error::Error;
};

/// @brief Input data are invalid (NaN coordinates, mismatched sizes, degenerate meshes, ...).
class InputError : public Error {
 public:
  using Error::Error;
};

/// @brief A computation's numbers broke down: the simulated state became non-finite (a time step
///        beyond the stability limit, a too stiff reaction), named by step, node and field.
class NumericalError : public Error {
 public:
  using Error::Error;
};

/// @brief A requested device or backend is not available in this build or on this machine.
class DeviceError : public Error {
 public:
  using Error::Error;
};

/// @brief Under MPI: another rank failed and has printed its own message; this rank (rank 0, which
///        coordinated the ranks) ends with a non-zero exit and prints nothing more.
class ReportedOnAnotherRank : public Error {
 public:
  using Error::Error;
};

}  // namespace cardiobo
