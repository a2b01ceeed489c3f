// Recorded ECGs from text tables and HDF5 arrays; the CSV export (io/ecg_table.hpp).

#include "cardiobo/io/ecg_table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <cmath>
#include <limits>
#include <string_view>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "io/text_fields.hpp"

namespace cardiobo {

namespace {

std::string extension_of(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

bool is_missing(std::string_view cell) {
  return cell.empty() || cell == "nan" || cell == "NaN" || cell == "NAN" || cell == "NA" || cell == "-";
}

std::vector<double> uniform_times(long samples, double rate_hz) {
  std::vector<double> times(static_cast<size_t>(samples));
  for (long s = 0; s < samples; ++s) times[static_cast<size_t>(s)] = 1000.0 * static_cast<double>(s) / rate_hz;
  return times;
}

EcgRecording read_table(const std::string& path, const EcgTableOptions& options) {
  const std::string content = text::read_whole_file(path);
  const auto lines = text::split_lines(content);
  EcgRecording recording;
  recording.source = path;
  char separator = ',';
  long time_column = -1;
  long columns = 0;
  std::vector<double> values;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = text::trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const std::string where = path + ":" + std::to_string(i + 1);
    if (columns == 0) {
      separator = line.find('\t') != line.npos ? '\t' : (line.find(';') != line.npos && line.find(',') == line.npos) ? ';' : ',';
      const auto header = text::split_csv(line, separator);
      columns = static_cast<long>(header.size());
      if (!options.rate_hz) {
        time_column = 0;
        if (!options.time_column.empty()) {
          const auto found = std::find(header.begin(), header.end(), options.time_column);
          if (found == header.end()) {
            throw FileError(where + ": header: no time column '" + options.time_column + "' (--time-column)");
          }
          time_column = static_cast<long>(found - header.begin());
        }
      }
      for (long c = 0; c < columns; ++c) {
        if (c == time_column) continue;
        if (header[static_cast<size_t>(c)].empty()) {
          throw FileError(fmt::format("{}: header: column {} has no name", where, c + 1));
        }
        recording.names.emplace_back(header[static_cast<size_t>(c)]);
      }
      if (recording.names.empty()) throw FileError(where + ": header: no lead column");
      continue;
    }
    const auto cells = text::split_csv(line, separator);
    if (static_cast<long>(cells.size()) != columns) {
      throw FileError(fmt::format("{}: {} fields, the header has {}", where, cells.size(), columns));
    }
    for (long c = 0; c < columns; ++c) {
      const std::string_view cell = cells[static_cast<size_t>(c)];
      double value = std::numeric_limits<double>::quiet_NaN();
      if (c == time_column) {
        if (!text::parse_double(cell, value) || !std::isfinite(value)) {
          throw FileError(fmt::format("{}: column {}: time '{}' is not a number", where, c + 1, cell));
        }
        recording.times_ms.push_back(value * options.ms_per_time_unit);
        continue;
      }
      if (!is_missing(cell) && (!text::parse_double(cell, value) || std::isinf(value))) {
        throw FileError(fmt::format("{}: column {} ({}): '{}' is not a number", where, c + 1,
                                    recording.names[static_cast<size_t>(c - (time_column >= 0 && c > time_column))],
                                    cell));
      }
      values.push_back(value);
    }
  }
  if (columns == 0) throw FileError(path + ": no header line (a time column and one column per lead)");
  const long leads = static_cast<long>(recording.names.size());
  const long samples = static_cast<long>(values.size()) / leads;
  recording.values = Eigen::Map<const MatrixRM>(values.data(), samples, leads);
  if (options.rate_hz) recording.times_ms = uniform_times(samples, *options.rate_hz);
  return recording;
}

EcgRecording read_arrays(const std::string& path, const EcgTableOptions& options) {
  const h5::File file = h5::File::open_read(path);
  EcgRecording recording;
  recording.source = path;
  recording.names = file.read_strings(options.names_dataset);
  std::vector<std::uint64_t> dims;
  const std::vector<double> values = file.read<double>(options.values_dataset, &dims);
  const auto leads = static_cast<std::uint64_t>(recording.names.size());
  if (dims.size() != 2 || (dims[1] != leads && dims[0] != leads)) {
    std::string shape;
    for (size_t d = 0; d < dims.size(); ++d) shape += (d ? "×" : "") + std::to_string(dims[d]);
    throw FileError(fmt::format("{}: {}: shape {}, expected samples × {} or {} × samples ({} names in {})", path,
                                options.values_dataset, shape, leads, leads, leads, options.names_dataset));
  }
  const MatrixRM table = Eigen::Map<const MatrixRM>(values.data(), static_cast<long>(dims[0]), static_cast<long>(dims[1]));
  // Samples × leads unless only the other way round fits the names (MATLAB writes arrays transposed).
  recording.values = dims[1] == leads ? table : MatrixRM(table.transpose());
  const long samples = recording.values.rows();
  if (!options.times_dataset.empty()) {
    recording.times_ms = file.read_vector<double>(options.times_dataset, samples);
    for (double& t : recording.times_ms) t *= options.ms_per_time_unit;
  } else if (options.rate_hz) {
    recording.times_ms = uniform_times(samples, *options.rate_hz);
  } else {
    throw InputError(path + ": no sampling instants: give --times DATASET or --rate-hz");
  }
  return recording;
}

}  // namespace

EcgRecording read_ecg_recording(const std::string& path, const EcgTableOptions& options) {
  if (options.rate_hz && !(*options.rate_hz > 0.0 && std::isfinite(*options.rate_hz))) {
    throw InputError(fmt::format("--rate-hz {}: must be a positive number", *options.rate_hz));
  }
  const std::string extension = extension_of(path);
  if (extension == ".csv" || extension == ".tsv" || extension == ".txt") return read_table(path, options);
  if (extension == ".h5" || extension == ".hdf5" || extension == ".mat") return read_arrays(path, options);
  throw FileError(path + ": unknown recording format '" + extension + "' (accepted: .csv, .tsv, .txt, .h5, .hdf5, .mat)");
}

void write_ecg_csv(const std::string& path, const std::vector<double>& times_ms, const std::vector<std::string>& names,
                   const MatrixRM& values) {
  std::string out = "t_ms";
  for (const std::string& name : names) out += "," + name;
  out += "\n";
  for (long s = 0; s < values.rows(); ++s) {
    out += fmt::format("{:.9g}", times_ms[static_cast<size_t>(s)]);
    for (long l = 0; l < values.cols(); ++l) out += fmt::format(",{:.9g}", values(s, l));
    out += "\n";
  }
  write_text_file_atomically(path, out);
}

}  // namespace cardiobo
