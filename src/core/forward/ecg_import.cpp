// A recorded ECG onto the model's electrodes and sampling (ecg_import.hpp, docs/ecg-import.md).

#include "cardiobo/forward/ecg_import.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/heart_identity.hpp"

namespace cardiobo {

MatrixRM resample_recording(const EcgRecording& recording, const std::vector<double>& model_times_ms,
                            double start_ms) {
  const std::vector<double>& t = recording.times_ms;
  const long samples = static_cast<long>(t.size());
  if (samples < 2) throw InputError(recording.source + ": needs at least 2 samples, found " + std::to_string(samples));
  const double model_interval =
      model_times_ms.size() > 1 ? model_times_ms[1] - model_times_ms[0] : 0.0;
  // Rounding of times printed in ms (e.g. 0.1 + 0.2) must not refuse a window that ends on the
  // last sample: a millionth of the recording's spacing is far below any real offset.
  const double slack = 1e-6 * (t.back() - t.front()) / static_cast<double>(samples - 1);
  MatrixRM out(static_cast<long>(model_times_ms.size()), recording.values.cols());
  for (size_t k = 0; k < model_times_ms.size(); ++k) {
    const double at = start_ms + model_times_ms[k];
    if (at < t.front() - slack || at > t.back() + slack) {
      throw InputError(fmt::format(
          "{}: the recording covers {:g}–{:g} ms, the model's window {:g}–{:g} ms (--start-ms {:g} + "
          "time.duration_ms); shorten time.duration_ms or move --start-ms",
          recording.source, t.front(), t.back(), start_ms + model_times_ms.front(),
          start_ms + model_times_ms.back(), start_ms));
    }
    const long upper = std::clamp(static_cast<long>(std::upper_bound(t.begin(), t.end(), at) - t.begin()), 1L, samples - 1);
    const double spacing = t[static_cast<size_t>(upper)] - t[static_cast<size_t>(upper - 1)];
    const double half_width = std::max(model_interval, spacing);
    long first = upper - 1;
    while (first > 0 && at - t[static_cast<size_t>(first - 1)] < half_width) --first;
    long last = upper;
    while (last + 1 < samples && t[static_cast<size_t>(last + 1)] - at < half_width) ++last;
    double weight_sum = 0.0;
    out.row(static_cast<long>(k)).setZero();
    for (long j = first; j <= last; ++j) {
      const double w = std::max(0.0, 1.0 - std::abs(t[static_cast<size_t>(j)] - at) / half_width);
      if (w == 0.0) continue;
      out.row(static_cast<long>(k)) += w * recording.values.row(j);
      weight_sum += w;
    }
    out.row(static_cast<long>(k)) /= weight_sum;
  }
  return out;
}

std::vector<long> measured_electrodes(const std::vector<std::string>& measured_names,
                                      const std::vector<std::string>& electrode_names, const std::string& source) {
  std::unordered_map<std::string, long> index;
  for (size_t e = 0; e < electrode_names.size(); ++e) index.emplace(electrode_names[e], static_cast<long>(e));
  std::vector<long> electrodes;
  std::vector<bool> seen(electrode_names.size(), false);
  for (const std::string& name : measured_names) {
    const auto found = index.find(name);
    if (found == index.end()) {
      throw InputError(fmt::format("{}: /electrode_names: '{}' is not an electrode of this torso ({} electrodes, "
                                   "{} … {})",
                                   source, name, electrode_names.size(), electrode_names.front(), electrode_names.back()));
    }
    if (seen[static_cast<size_t>(found->second)]) {
      throw InputError(source + ": /electrode_names: '" + name + "' is given twice");
    }
    seen[static_cast<size_t>(found->second)] = true;
    electrodes.push_back(found->second);
  }
  return electrodes;
}

MatrixRM restrict_transfer(const MatrixRM& transfer, const std::vector<long>& electrodes) {
  bool whole = static_cast<long>(electrodes.size()) == transfer.rows();
  for (size_t r = 0; whole && r < electrodes.size(); ++r) whole = electrodes[r] == static_cast<long>(r);
  if (whole) return transfer;
  MatrixRM rows(static_cast<long>(electrodes.size()), transfer.cols());
  for (size_t r = 0; r < electrodes.size(); ++r) rows.row(static_cast<long>(r)) = transfer.row(electrodes[r]);
  // The rows were referenced to the average of all electrodes; that common term cancels when
  // they are referenced again to the average of the kept ones.
  const Eigen::RowVectorXd mean = rows.colwise().mean();
  rows.rowwise() -= mean;
  return rows;
}

MatrixRM twelve_lead_of(const MatrixRM& ecg, const std::vector<long>& electrodes, const TwelveLead& twelve_lead) {
  const MatrixRM& m = twelve_lead.matrix;
  std::vector<long> column_of(static_cast<size_t>(m.cols()), -1);
  for (size_t c = 0; c < electrodes.size(); ++c) column_of[static_cast<size_t>(electrodes[c])] = static_cast<long>(c);
  MatrixRM restricted = MatrixRM::Zero(m.rows(), static_cast<long>(electrodes.size()));
  for (long e = 0; e < m.cols(); ++e) {
    if (m.col(e).cwiseAbs().maxCoeff() == 0.0) continue;
    if (column_of[static_cast<size_t>(e)] < 0) return {};
    restricted.col(column_of[static_cast<size_t>(e)]) = m.col(e);
  }
  return ecg * restricted.transpose();
}

Measurement import_recording(const EcgRecording& recording, const Geometry& geometry,
                             const std::vector<double>& model_times_ms, const EcgImportOptions& options,
                             EcgImportReport* report) {
  if (recording.values.rows() != static_cast<long>(recording.times_ms.size()) ||
      recording.values.cols() != static_cast<long>(recording.names.size())) {
    throw InputError(fmt::format("{}: {} × {} values for {} times and {} lead names", recording.source,
                                 recording.values.rows(), recording.values.cols(), recording.times_ms.size(),
                                 recording.names.size()));
  }
  for (size_t s = 1; s < recording.times_ms.size(); ++s) {
    if (!(recording.times_ms[s] > recording.times_ms[s - 1])) {
      throw InputError(fmt::format("{}: time column: not increasing at sample {} ({:g} ms after {:g} ms)",
                                   recording.source, s, recording.times_ms[s], recording.times_ms[s - 1]));
    }
  }
  for (const std::string& name : options.excluded) {
    if (std::find(recording.names.begin(), recording.names.end(), name) == recording.names.end()) {
      throw InputError(recording.source + ": --exclude " + name + ": no such lead in the recording");
    }
  }
  EcgImportReport local;
  EcgImportReport& r = report ? *report : local;
  std::vector<long> columns;
  std::vector<std::string> names;
  for (size_t c = 0; c < recording.names.size(); ++c) {
    const std::string& name = recording.names[c];
    if (std::find(options.excluded.begin(), options.excluded.end(), name) != options.excluded.end()) {
      r.excluded.push_back(name);
      continue;
    }
    columns.push_back(static_cast<long>(c));
    names.push_back(name);
  }
  const std::vector<long> electrodes = measured_electrodes(names, geometry.electrodes.names, recording.source);
  const MatrixRM resampled = resample_recording(recording, model_times_ms, options.start_ms);

  // The torso's order, so that a recording of every electrode gives synth's layout.
  std::vector<size_t> order(columns.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return electrodes[a] < electrodes[b]; });
  std::vector<long> kept_electrodes;
  std::vector<long> kept_columns;
  for (size_t k : order) {
    const long column = columns[k];
    if (!resampled.col(column).allFinite()) {
      r.incomplete.push_back(names[k]);
      continue;
    }
    kept_columns.push_back(column);
    kept_electrodes.push_back(electrodes[k]);
    r.kept.push_back(names[k]);
  }
  if (kept_columns.size() < 2) {
    throw InputError(fmt::format("{}: {} complete lead(s) left of {} (excluded {}, missing samples {}); the "
                                 "misfit needs at least 2",
                                 recording.source, kept_columns.size(), recording.names.size(), r.excluded.size(),
                                 r.incomplete.size()));
  }
  Measurement m;
  m.ecg.resize(resampled.rows(), static_cast<long>(kept_columns.size()));
  for (size_t c = 0; c < kept_columns.size(); ++c) {
    m.ecg.col(static_cast<long>(c)) = options.millivolts_per_unit * resampled.col(kept_columns[c]);
  }
  const Eigen::VectorXd mean = m.ecg.rowwise().mean();
  m.ecg.colwise() -= mean;
  m.times_ms = model_times_ms;
  for (long e : kept_electrodes) m.electrode_names.push_back(geometry.electrodes.names[static_cast<size_t>(e)]);
  m.heart = heart_identity(geometry.heart);
  m.ecg12 = twelve_lead_of(m.ecg, kept_electrodes, geometry.leads12);
  if (m.ecg12.size() > 0) m.leads12_names = geometry.leads12.lead_names;
  return m;
}

}  // namespace cardiobo
