#include "cardiobo/io/simulation_file.hpp"

#include <filesystem>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/estimate_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/xdmf.hpp"

namespace cardiobo {

namespace {

/// θ of B fields (N×B) from a dataset of shape N or B×N; FileError naming the dataset otherwise.
MatrixRM theta_of_dataset(const h5::File& file, const std::string& dataset, long nodes) {
  std::vector<std::uint64_t> dims;
  const auto values = file.read<double>(dataset, &dims);
  long fields = 0;
  if (dims.size() == 1 && static_cast<long>(dims[0]) == nodes) {
    fields = 1;
  } else if (dims.size() == 2 && static_cast<long>(dims[1]) == nodes) {
    fields = static_cast<long>(dims[0]);
  } else {
    std::string shape;
    for (size_t d = 0; d < dims.size(); ++d) shape += (d ? "×" : "") + std::to_string(dims[d]);
    throw FileError(file.name() + ": " + dataset + ": shape " + shape + ", expected " + std::to_string(nodes) +
                    " or B×" + std::to_string(nodes) + " (one value per heart node)");
  }
  MatrixRM theta(nodes, fields);
  for (long b = 0; b < fields; ++b) {
    for (long i = 0; i < nodes; ++i) theta(i, b) = values[static_cast<size_t>(b * nodes + i)];
  }
  return theta;
}

}  // namespace

MatrixRM read_theta(const std::string& path, const HeartIdentity& heart) {
  const h5::File file = h5::File::open_read(path);
  const std::string schema = h5::read_meta(file).schema;
  const long nodes = heart.nodes;
  if (schema == kThetaSchema) {
    h5::require_schema(file, kThetaSchema, 1);
    return theta_of_dataset(file, "/theta", nodes);  // a θ file carries no heart identity
  }
  if (schema == kEstimateSchema) {
    h5::require_schema(file, kEstimateSchema, kEstimateSchemaVersion);
    require_same_heart(file, read_heart_identity(file), heart);
    return theta_of_dataset(file, "/best/theta", nodes);
  }
  if (schema == kMeasurementSchema) {
    h5::require_schema(file, kMeasurementSchema, 1);
    require_same_heart(file, read_heart_identity(file), heart);
    if (!file.exists("/truth/theta")) {
      throw FileError(path + ": /truth/theta: missing; only a synthesised measurement knows its θ");
    }
    return theta_of_dataset(file, "/truth/theta", nodes);
  }
  if (schema == kSimulationSchema) {
    h5::require_schema(file, kSimulationSchema, 1);
    const long fields = file.attribute_int("/fields", "count");
    MatrixRM theta(nodes, fields);
    for (long b = 0; b < fields; ++b) {
      theta.col(b) = theta_of_dataset(file, "/fields/" + std::to_string(b) + "/theta", nodes).col(0);
    }
    return theta;
  }
  throw FileError(path + ": /meta/schema: is '" + schema + "'; θ is read from a " + kThetaSchema + ", " +
                  kEstimateSchema + " (its best θ), " + kSimulationSchema + " (every field's θ) or synthesised " +
                  kMeasurementSchema + " (its truth) file");
}

void write_theta(const std::string& path, const MatrixRM& theta, const std::string& config_yaml, std::uint64_t seed) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kThetaSchema, 1, config_yaml, seed);
    const MatrixRM field_major = theta.transpose();
    file.write_matrix("/theta", field_major);
    file.set_attribute("/theta", "layout", std::string("fields x nodes; healthy 0.15, infarct 0.5"));
    file.close();
  }
  output.commit();
}

void write_simulation(const std::string& path, const Geometry& geometry, const MatrixRM& theta,
                      const SimulationResult& result, const SimulationProblem& problem, const std::string& simulator,
                      const std::string& config_yaml, std::uint64_t seed) {
  const double ms = problem.model.ms_per_unit;
  const long n = result.nodes, fields = result.fields, samples = result.samples(), leads = result.leads;
  const long snapshots = static_cast<long>(result.snapshot_times.size());
  AtomicOutput output(path);
  const std::string h5_name = std::filesystem::path(path).filename().string();
  XdmfWriter xdmf(h5_name);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kSimulationSchema, 1, config_yaml, seed);
    file.set_attribute("/meta", "simulator", simulator);
    file.set_attribute("/meta", "heart", geometry.name);
    write_heart_grid(file, xdmf, geometry.heart);
    std::vector<double> times_ms;
    for (double t : result.sample_times) times_ms.push_back(t * ms);
    file.write("/ecg/times_ms", times_ms);
    file.write_strings("/ecg/electrode_names", geometry.electrodes.names);
    file.write_strings("/ecg/leads12_names", geometry.leads12.lead_names);
    file.set_attribute("/ecg", "units", std::string("mV, average-referenced over the electrodes"));
    file.create_group("/fields");
    file.set_attribute("/fields", "count", static_cast<std::int64_t>(fields));
    file.set_attribute("/fields", "dt_ms", problem.dt * ms);
    file.set_attribute("/fields", "duration_ms", problem.duration * ms);
    for (long b = 0; b < fields; ++b) {
      const std::string group = "/fields/" + std::to_string(b);
      std::vector<double> theta_b(static_cast<size_t>(n)), activation(static_cast<size_t>(n)), repolarisation(static_cast<size_t>(n));
      for (long i = 0; i < n; ++i) {
        theta_b[static_cast<size_t>(i)] = theta(i, b);
        activation[static_cast<size_t>(i)] = result.activation[static_cast<size_t>(i * fields + b)] * ms;
        repolarisation[static_cast<size_t>(i)] = result.repolarisation[static_cast<size_t>(i * fields + b)] * ms;
      }
      file.write(group + "/theta", theta_b);
      file.write(group + "/activation_ms", activation);
      file.write(group + "/repolarisation_ms", repolarisation);
      const std::string suffix = fields > 1 ? "_" + std::to_string(b) : "";
      xdmf.add_attribute("heart", "theta" + suffix, group + "/theta", XdmfNumber::Float64);
      xdmf.add_attribute("heart", "activation_ms" + suffix, group + "/activation_ms", XdmfNumber::Float64);
      xdmf.add_attribute("heart", "repolarisation_ms" + suffix, group + "/repolarisation_ms", XdmfNumber::Float64);
      if (leads > 0) {
        Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> ecg(
            result.ecg.data() + b * samples * leads, samples, leads);
        file.write_matrix(group + "/ecg", ecg);
        const Eigen::MatrixXd ecg12 = ecg.cast<double>() * geometry.leads12.matrix.transpose();
        file.write_matrix(group + "/ecg12", ecg12);
      }
      if (snapshots > 0) {
        std::vector<float> u(static_cast<size_t>(snapshots * n));
        for (long s = 0; s < snapshots; ++s) {
          for (long i = 0; i < n; ++i) u[static_cast<size_t>(s * n + i)] = result.snapshots[static_cast<size_t>((s * n + i) * fields + b)];
        }
        file.write(group + "/u", u.data(), {static_cast<std::uint64_t>(snapshots), static_cast<std::uint64_t>(n)});
        std::vector<double> snapshot_ms;
        for (double t : result.snapshot_times) snapshot_ms.push_back(t * ms);
        file.write(group + "/u_times_ms", snapshot_ms);
        xdmf.add_time_series("heart", "u" + suffix, group + "/u", XdmfNumber::Float32, snapshot_ms);
      }
    }
    file.close();
  }
  xdmf.write(std::filesystem::path(path).replace_extension(".xdmf").string());
  output.commit();
}

}  // namespace cardiobo
