// cardiobo simulate: Aliev–Panfilov on a prepared heart for one or more θ fields; ECG and
// activation maps into a simulation file (+ XDMF).

#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <cmath>
#include <optional>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/simulation_file.hpp"

namespace cardiobo::app {

namespace {

struct SimulateOptions {
  CommonOptions common;
  std::string heart_file;
  std::string theta_file;
  std::vector<std::string> infarcts;
  bool healthy = false;
  std::string output;
  std::string precision = "float32";
  std::optional<double> duration_ms, dt_ms, snapshot_ms;
};

int run_simulate(const SimulateOptions& options, const Device& device) {
  std::vector<ConfigOverride> overrides = overrides_of(options.common);
  // Full precision: std::to_string keeps six decimals and would turn --dt 1e-7 into 0 (automatic).
  if (options.duration_ms) overrides.push_back({"time.duration_ms", fmt::format("{:.17g}", *options.duration_ms)});
  if (options.dt_ms) overrides.push_back({"time.dt_ms", fmt::format("{:.17g}", *options.dt_ms)});
  if (options.snapshot_ms) overrides.push_back({"time.snapshot_interval_ms", fmt::format("{:.17g}", *options.snapshot_ms)});
  const ForwardConfig config = read_forward_config(load_config(options.common, overrides, DefaultConfig::Simulation));
  if (!Communicator::world().is_root()) return 0;
  const bool by_spec = options.healthy || !options.infarcts.empty();
  if (options.theta_file.empty() == !by_spec) {
    throw InputError("simulate: give either --theta FILE, or --healthy and/or --infarct SPEC (repeatable)");
  }
  refuse_outputs_over_inputs({options.output, xdmf_beside(options.output)}, {options.heart_file, options.theta_file});
  { const AtomicOutput probe(options.output); }  // a bad output folder is found before the run, not after it
  const Geometry geometry = read_geometry(options.heart_file);
  const PreparedHeart prepared = read_prepared(options.heart_file);
  MatrixRM theta;
  if (!options.theta_file.empty()) {
    theta = read_theta(options.theta_file, heart_identity(geometry.heart));
    validate_theta(theta, geometry.heart.size(), options.theta_file);
  } else {
    const long first_infarct = options.healthy ? 1 : 0;
    theta.resize(geometry.heart.size(), first_infarct + static_cast<long>(options.infarcts.size()));
    if (options.healthy) theta.col(0).setConstant(kHealthyTheta);
    for (size_t b = 0; b < options.infarcts.size(); ++b) {
      theta.col(first_infarct + static_cast<long>(b)) = infarct_theta(geometry.heart, options.infarcts[b]);
    }
  }
  const SimulationProblem problem = make_problem(geometry.heart, prepared, config);
  const auto simulator =
      make_ensemble_simulator(device, problem, options.precision == "float64" ? Precision::Float64 : Precision::Float32);
  spdlog::info("simulating {} field(s) × {} nodes for {:.0f} ms: dt = {:.4f} ms, {} steps, {} ({:.0f} non-zeros/row)",
               theta.cols(), geometry.heart.size(), config.time.duration_ms, problem.dt * config.model.ms_per_unit,
               problem.steps(), simulator->description(), prepared.nonzeros_per_row());
  const auto start = std::chrono::steady_clock::now();
  const SimulationResult result = simulator->run(theta);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double node_steps = static_cast<double>(geometry.heart.size()) * problem.steps() * theta.cols();
  spdlog::info("simulated in {:.2f} s ({:.3g} node-steps/s)", seconds, node_steps / seconds);
  long activated = 0;
  for (float t : result.activation) activated += std::isfinite(t) ? 1 : 0;
  spdlog::info("activated {:.1f}% of node-fields", 100.0 * activated / static_cast<double>(result.activation.size()));
  write_simulation(options.output, geometry, theta, result, problem, simulator->description(), to_yaml(config), config.seed);
  spdlog::info("wrote {} (+ .xdmf)", options.output);
  return 0;
}

}  // namespace

Runner register_simulate(CLI::App& app) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* command = app.add_subcommand(
      "simulate", "Simulate Aliev-Panfilov electrophysiology and the 120-lead ECG for θ fields on a prepared heart");
  add_forward_model_options(*command, options->common);
  command->add_option("heart", options->heart_file, "Prepared heart file (`cardiobo prepare`)")->required();
  command->add_option("--theta", options->theta_file,
                      "θ from a file: a θ file (/theta, N or B×N values), an estimate (its best θ), a simulation "
                      "(its fields' θ) or a synthesised ECG (its truth)");
  command->add_flag("--healthy", options->healthy, "A healthy field (θ = 0.15 everywhere), first, before any --infarct");
  command->add_option("--infarct", options->infarcts,
                      "Infarct θ field, e.g. \"segments=7,8 theta=0.5\" (healthy 0.15 elsewhere); repeat for more fields")
      ->take_all();
  command->add_option("-o,--output", options->output, "Simulation file to write (HDF5), e.g. sim.h5")->required();
  command->add_option("--precision", options->precision, "float32 (default) or float64")
      ->check(CLI::IsMember({"float32", "float64"}));
  command->add_option("--duration", options->duration_ms, "Simulated time in ms (time.duration_ms)");
  command->add_option("--dt", options->dt_ms, "Time step in ms (time.dt_ms; default automatic)");
  command->add_option("--snapshots", options->snapshot_ms, "Record u every this many ms (time.snapshot_interval_ms)");
  return [options](const Device& device) { return run_simulate(*options, device); };
}

}  // namespace cardiobo::app
