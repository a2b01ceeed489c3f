#pragma once
/// @file io/ecg_table.hpp
/// @brief Recorded ECGs in the formats they come in (docs/ecg-import.md): a delimited text table
///        (a time column and one column per lead, named in a header) or arrays in an HDF5 file
///        (MATLAB v7.3 files are HDF5); and the CSV that `cardiobo ecg export` writes.

#include <optional>
#include <string>
#include <vector>

#include "cardiobo/forward/ecg_import.hpp"

namespace cardiobo {

/// @brief Where the samples, names and instants are in a recording file.
struct EcgTableOptions {
  std::string time_column;              ///< table: the time column's header; empty: the first column
  double ms_per_time_unit = 1.0;        ///< 1000 when the times are in seconds
  std::optional<double> rate_hz;        ///< no time column or dataset: sample s is at s / rate
  std::string values_dataset = "/ecg";  ///< HDF5: samples × leads (or leads × samples)
  std::string names_dataset = "/electrode_names";
  std::string times_dataset;            ///< HDF5: the instants; empty: --rate-hz
};

/// @brief Reads a recording: .csv, .tsv or .txt as a table (separator from the header: tab, ';'
///        or ','; lines starting with '#' skipped; an empty cell or nan/NA a missing sample),
///        .h5, .hdf5 or .mat as HDF5 arrays. FileError naming the file, line and column, or the
///        dataset, for anything that cannot be read.
EcgRecording read_ecg_recording(const std::string& path, const EcgTableOptions& options);

/// @brief Writes "t_ms,<name>,…" and one row per instant (9 significant digits), atomically.
void write_ecg_csv(const std::string& path, const std::vector<double>& times_ms, const std::vector<std::string>& names,
                   const MatrixRM& values);

}  // namespace cardiobo
