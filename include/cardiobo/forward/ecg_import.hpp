#pragma once
/// @file forward/ecg_import.hpp
/// @brief A recorded body-surface ECG made into a measurement of one heart (docs/ecg-import.md):
///        its leads matched by name to the torso's electrodes, leads that are excluded or hold a
///        missing sample dropped, the rest re-referenced to their own average and resampled to
///        the model's sampling. The model is restricted to the same electrodes and re-referenced
///        the same way (restrict_transfer), so the misfit compares like with like whatever
///        reference the recording used. Reading CSV or HDF5 recordings: io/ecg_table.hpp.

#include <string>
#include <vector>

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "cardiobo/support/types.hpp"

namespace cardiobo {

/// @brief A recording as it was read: S samples of K named leads (NaN: a missing sample).
struct EcgRecording {
  std::string source;               ///< the file, for messages
  std::vector<double> times_ms;     ///< S, increasing
  std::vector<std::string> names;   ///< K column names
  MatrixRM values;                  ///< S × K, in the recording's units
};

/// @brief How to read a recording onto the model's sampling.
struct EcgImportOptions {
  double millivolts_per_unit = 1.0;      ///< 1e-3 for µV, 1e3 for V
  double start_ms = 0.0;                 ///< recording time of the model's t = 0 (the stimulus)
  std::vector<std::string> excluded;     ///< leads left out of the misfit (bad contacts)
};

/// @brief What an import kept and dropped, for the log.
struct EcgImportReport {
  std::vector<std::string> kept, excluded, incomplete;  ///< incomplete: a NaN sample in the window
};

/// @brief The samples of @p recording at @p model_times_ms (recording time start_ms + t), each a
///        Bartlett (triangle) weighted mean of the recording's samples within ±Δ of the instant,
///        Δ = max(model interval, recording interval near it): linear interpolation when the
///        recording is coarser than the model, an anti-aliasing average when it is finer. Lead
///        columns stay in the recording's order. InputError naming the source when the recording
///        does not cover the window.
MatrixRM resample_recording(const EcgRecording& recording, const std::vector<double>& model_times_ms,
                            double start_ms);

/// @brief The measurement of @p recording on @p geometry's electrodes: names matched exactly
///        (InputError naming an unknown column), excluded and incomplete leads dropped, the kept
///        leads in the torso's electrode order, in mV, re-referenced to their average at every
///        instant, and the 12-lead ECG when every electrode it needs is kept.
Measurement import_recording(const EcgRecording& recording, const Geometry& geometry,
                             const std::vector<double>& model_times_ms, const EcgImportOptions& options,
                             EcgImportReport* report = nullptr);

/// @brief Indices into @p electrode_names of the measurement's leads @p measured_names, in the
///        measurement's order; InputError "<source>: /electrode_names: ..." for a name that is
///        not an electrode of the torso, or one given twice.
std::vector<long> measured_electrodes(const std::vector<std::string>& measured_names,
                                      const std::vector<std::string>& electrode_names, const std::string& source);

/// @brief The rows @p electrodes of an average-referenced transfer matrix, re-referenced to their
///        own average: the model of a recording that holds only those electrodes. The full,
///        ordered set returns @p transfer unchanged (bit for bit).
MatrixRM restrict_transfer(const MatrixRM& transfer, const std::vector<long>& electrodes);

/// @brief The 12-lead ECG (T × 12) of a measurement's leads when every electrode
///        @p twelve_lead uses (a non-zero column of its matrix) is among @p electrodes; else an
///        empty matrix. The leads are differences, so the reference cancels.
MatrixRM twelve_lead_of(const MatrixRM& ecg, const std::vector<long>& electrodes, const TwelveLead& twelve_lead);

}  // namespace cardiobo
