// cardiobo synth: a synthetic measurement — the ECG of a planted infarct on a prepared heart,
// with white noise at a given SNR (σ² = mean(Y²)/10^(SNR/10)) — for estimate's tests, demos and studies.

#include <spdlog/spdlog.h>

#include <filesystem>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/forward/measurement.hpp"

namespace cardiobo::app {

namespace {

struct SynthOptions {
  CommonOptions common;
  std::string heart_file, theta_file, infarct, output;
  double snr_db = 20.0;
  std::uint64_t seed = 1;
};

int run_synth(const SynthOptions& options, const Device& device) {
  const ForwardConfig config =
      read_forward_config(load_config(options.common, overrides_of(options.common), DefaultConfig::Simulation));
  if (!Communicator::world().is_root()) return 0;
  if (options.theta_file.empty() == options.infarct.empty()) {
    throw InputError("synth: give either --theta FILE or --infarct SPEC");
  }
  refuse_outputs_over_inputs({options.output}, {options.heart_file, options.theta_file});
  { const AtomicOutput probe(options.output); }
  const Geometry geometry = read_geometry(options.heart_file);
  const PreparedHeart prepared = read_prepared(options.heart_file);
  Eigen::VectorXd theta;
  if (!options.theta_file.empty()) {
    const MatrixRM fields = read_theta(options.theta_file, heart_identity(geometry.heart));
    if (fields.cols() != 1) throw InputError(options.theta_file + ": /theta: synth takes one field, found " + std::to_string(fields.cols()));
    theta = fields.col(0);
  } else {
    theta = infarct_theta(geometry.heart, options.infarct);
  }
  const SimulationProblem problem = make_problem(geometry.heart, prepared, config);
  const auto simulator = make_ensemble_simulator(device, problem, Precision::Float32);
  const SimulationResult result = simulator->run(theta);
  Measurement measurement;
  measurement.ecg = result.ecg_of(0);
  for (double t : result.sample_times) measurement.times_ms.push_back(t * config.model.ms_per_unit);
  measurement.electrode_names = geometry.electrodes.names;
  measurement.heart = heart_identity(geometry.heart);
  measurement.snr_db = options.snr_db;
  measurement.truth_theta = theta;
  const double sigma = add_measurement_noise(measurement.ecg, options.snr_db, options.seed);
  measurement.ecg12 = measurement.ecg * geometry.leads12.matrix.transpose();
  measurement.leads12_names = geometry.leads12.lead_names;
  write_measurement(options.output, measurement, to_yaml(config), options.seed);
  long infarcted = 0;
  for (long i = 0; i < theta.size(); ++i) infarcted += theta(i) > 0.5 * (kHealthyTheta + kInfarctTheta) ? 1 : 0;
  spdlog::info("wrote {}: {} samples × {} leads, noise σ = {:.4g} mV at {} dB, infarct {:.1f}% of nodes", options.output,
               measurement.ecg.rows(), measurement.ecg.cols(), sigma, options.snr_db,
               100.0 * infarcted / static_cast<double>(theta.size()));
  return 0;
}

}  // namespace

Runner register_synth(CLI::App& app) {
  auto options = std::make_shared<SynthOptions>();
  CLI::App* command = app.add_subcommand(
      "synth", "Make a synthetic ECG measurement: simulate a planted infarct and add white noise at an SNR");
  add_forward_model_options(*command, options->common);
  command->add_option("heart", options->heart_file, "Prepared heart file (`cardiobo prepare`)")->required();
  command->add_option("--infarct", options->infarct, "Planted infarct, e.g. \"segments=7,8 theta=0.5\"");
  command->add_option("--theta", options->theta_file, "Or θ from a file with one field: a θ file, an estimate (its best θ), a simulation or a synthesised ECG");
  command->add_option("--snr-db", options->snr_db, "Signal-to-noise ratio of the added white noise in dB")->capture_default_str();
  command->add_option("--seed", options->seed, "Seed of the noise")->capture_default_str()->check(seed_range());
  command->add_option("-o,--output", options->output, "Measurement file to write (HDF5, schema cardiobo.ecg)")->required();
  return [options](const Device& device) { return run_synth(*options, device); };
}

}  // namespace cardiobo::app
