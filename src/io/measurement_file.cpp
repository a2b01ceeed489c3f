// The ECG measurement file (docs/file-formats.md, cardiobo.ecg).

#include <cmath>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "cardiobo/io/measurement_file.hpp"

namespace cardiobo {

void write_measurement(const std::string& path, const Measurement& measurement, const std::string& config_yaml,
                       std::uint64_t seed) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kMeasurementSchema, 1, config_yaml, seed);
    write_heart_identity(file, measurement.heart);
    file.write_matrix("/ecg", measurement.ecg);
    file.set_attribute("/ecg", "units", std::string("mV, samples x electrodes, average-referenced"));
    file.write("/times_ms", measurement.times_ms);
    file.write_strings("/electrode_names", measurement.electrode_names);
    if (measurement.ecg12.size() > 0) {
      file.write_matrix("/ecg12", measurement.ecg12);
      file.set_attribute("/ecg12", "units", std::string("mV, standard leads"));
      file.write_strings("/leads12_names", measurement.leads12_names);
    }
    if (measurement.snr_db) file.set_attribute("/meta", "snr_db", *measurement.snr_db);
    if (measurement.truth_theta) {
      const std::vector<double> theta(measurement.truth_theta->data(),
                                      measurement.truth_theta->data() + measurement.truth_theta->size());
      file.write("/truth/theta", theta);
    }
    file.close();
  }
  output.commit();
}

Measurement read_measurement(const std::string& path) {
  const h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kMeasurementSchema, 1);
  Measurement m;
  m.heart = read_heart_identity(file);
  std::vector<std::uint64_t> dims;
  const std::vector<double> values = file.read<double>("/ecg", &dims);
  if (dims.size() != 2) throw FileError(path + ": /ecg: expected a 2-D dataset (samples × leads)");
  m.ecg = Eigen::Map<const MatrixRM>(values.data(), static_cast<long>(dims[0]), static_cast<long>(dims[1]));
  m.times_ms = file.read_vector<double>("/times_ms", m.ecg.rows());
  m.electrode_names = file.read_strings("/electrode_names");
  if (m.ecg.rows() < 2 || m.ecg.cols() < 1) throw FileError(path + ": /ecg: needs at least 2 samples of 1 lead");
  if (static_cast<long>(m.electrode_names.size()) != m.ecg.cols()) {
    throw FileError(path + ": /electrode_names: " + std::to_string(m.electrode_names.size()) + " names for " +
                    std::to_string(m.ecg.cols()) + " leads of /ecg");
  }
  for (long k = 0; k < m.ecg.size(); ++k) {
    if (!std::isfinite(m.ecg.data()[k])) {
      throw FileError(path + ": /ecg: sample " + std::to_string(k / m.ecg.cols()) + ", lead " +
                      std::to_string(k % m.ecg.cols()) + " is not finite");
    }
  }
  for (size_t s = 1; s < m.times_ms.size(); ++s) {
    if (!(m.times_ms[s] > m.times_ms[s - 1])) throw FileError(path + ": /times_ms: not increasing at sample " + std::to_string(s));
  }
  if (file.exists("/ecg12")) {
    m.ecg12 = file.read_matrix<double>("/ecg12", m.ecg.rows(), 12);
    m.leads12_names = file.read_strings("/leads12_names");
  }
  if (file.has_attribute("/meta", "snr_db")) m.snr_db = file.attribute_double("/meta", "snr_db");
  if (file.exists("/truth/theta")) {
    const std::vector<double> theta = file.read_vector<double>("/truth/theta", m.heart.nodes);
    m.truth_theta = Eigen::Map<const Eigen::VectorXd>(theta.data(), static_cast<long>(theta.size()));
  }
  return m;
}

}  // namespace cardiobo
