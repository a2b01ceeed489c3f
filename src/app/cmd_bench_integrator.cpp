// cardiobo bench integrator: the time integrator's accuracy against its cost on a prepared heart
// (docs/simulation.md, "Time integration"). A reference run — forward Euler in float64 at a tenth
// of the default step, on the CPU — then each scheme (reaction sub-steps M at a fraction of the
// diffusion's stability limit) on the device in each precision it offers, all fields of one
// scheme as one ensemble run: steps, wall time and its ratio to the first scheme's (forward Euler
// at the old default, 1@0.5), and the largest activation, repolarisation and ECG errors over the
// fields against the accuracy bounds of docs/simulation.md (1 ms, 2 ms, 1 %).

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "app/app.hpp"
#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/prepared_file.hpp"

namespace cardiobo::app {

namespace {

struct BenchIntegratorOptions {
  CommonOptions common;
  std::string heart_file;
  std::vector<std::string> infarcts = {"segments=1 theta=0.15", "segments=7,8 theta=0.5", "segments=3,4,9,10 theta=0.5"};
  std::vector<std::string> schemes = {"1@0.5", "2@0.5", "4@0.5", "3@0.65", "4@0.65", "4@0.9"};
  double reference_factor = 10.0;
};

constexpr double kActivationBoundMs = 1.0, kRepolarisationBoundMs = 2.0, kEcgBoundPercent = 1.0;

struct Scheme {
  long substeps = 1;
  double safety = 0.5;
};

Scheme parse_scheme(const std::string& text) {
  const size_t at = text.find('@');
  Scheme scheme;
  try {
    if (at == std::string::npos) throw std::invalid_argument(text);
    size_t used = 0;
    scheme.substeps = std::stol(text.substr(0, at), &used);
    if (used != at) throw std::invalid_argument(text);
    const std::string safety = text.substr(at + 1);
    scheme.safety = std::stod(safety, &used);
    if (used != safety.size()) throw std::invalid_argument(text);
  } catch (const std::exception&) {
    throw InputError("--schemes: \"" + text + "\": expected SUBSTEPS@SAFETY, e.g. 4@0.5");
  }
  if (scheme.substeps < 1 || scheme.substeps > 64 || !(scheme.safety > 0.0 && scheme.safety <= 1.0)) {
    throw InputError("--schemes: \"" + text + "\": sub-steps in [1, 64], safety in (0, 1]");
  }
  return scheme;
}

struct Run {
  SimulationResult result;
  double seconds = 0.0;
  long steps = 0;
  double dt_ms = 0.0;
};

Run simulate(const Device& device, const SimulationProblem& problem, const MatrixRM& theta, Precision precision) {
  const auto simulator = make_ensemble_simulator(device, problem, precision);
  const auto start = std::chrono::steady_clock::now();
  Run run;
  run.result = simulator->run(theta);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.steps = problem.steps();
  run.dt_ms = problem.dt * problem.model.ms_per_unit;
  return run;
}

struct Errors {
  double activation_ms = 0.0, repolarisation_ms = 0.0, ecg_percent = 0.0;
  double activation_mean_ms = 0.0;
  long activation_over = 0;  ///< node-fields whose activation is off by more than the bound
  long unmatched = 0;  ///< nodes that crossed in one run and not in the other
};

/// The largest error over nodes and fields of @p run against @p reference (times in ms). A
/// crossing that one run records and the other does not counts as unmatched, unless it lies
/// within the quantity's bound of the end, where the other run's may simply fall after it.
Errors compare(const SimulationResult& run, const SimulationResult& reference, double ms_per_unit, double duration_ms) {
  Errors errors;
  const auto largest = [&](const std::vector<float>& a, const std::vector<float>& b, double bound_ms, double& into) {
    for (size_t i = 0; i < a.size(); ++i) {
      if (std::isnan(a[i]) != std::isnan(b[i])) {
        const double recorded_ms = ms_per_unit * static_cast<double>(std::isnan(a[i]) ? b[i] : a[i]);
        if (recorded_ms < duration_ms - bound_ms) ++errors.unmatched;
      } else if (!std::isnan(a[i])) {
        into = std::max(into, ms_per_unit * std::abs(static_cast<double>(a[i]) - static_cast<double>(b[i])));
      }
    }
  };
  largest(run.activation, reference.activation, kActivationBoundMs, errors.activation_ms);
  // The largest error can sit at one marginal node (a late, barely reached one), so the mean
  // and the count over the bound say how widespread it is.
  long activated = 0;
  for (size_t i = 0; i < run.activation.size(); ++i) {
    if (std::isnan(run.activation[i]) || std::isnan(reference.activation[i])) continue;
    const double error = ms_per_unit * std::abs(static_cast<double>(run.activation[i]) - reference.activation[i]);
    errors.activation_mean_ms += error;
    errors.activation_over += error > kActivationBoundMs ? 1 : 0;
    ++activated;
  }
  if (activated > 0) errors.activation_mean_ms /= static_cast<double>(activated);
  largest(run.repolarisation, reference.repolarisation, kRepolarisationBoundMs, errors.repolarisation_ms);
  for (long b = 0; b < run.fields; ++b) {
    const MatrixRM ours = run.ecg_of(b), theirs = reference.ecg_of(b);
    errors.ecg_percent = std::max(errors.ecg_percent, 100.0 * (ours - theirs).norm() / theirs.norm());
  }
  return errors;
}

int run_bench_integrator(const BenchIntegratorOptions& options, const Device& device) {
  ForwardConfig config =
      read_forward_config(load_config(options.common, overrides_of(options.common), DefaultConfig::Simulation));
  if (config.time.dt_ms > 0.0) throw InputError("time.dt_ms: the benchmark chooses the steps; leave it automatic");
  if (!(options.reference_factor >= 1.0)) throw InputError("--reference-factor: must be at least 1");
  std::vector<Scheme> schemes;
  for (const std::string& text : options.schemes) schemes.push_back(parse_scheme(text));
  const Geometry geometry = read_geometry(options.heart_file);
  const PreparedHeart prepared = read_prepared(options.heart_file);
  MatrixRM theta(geometry.heart.size(), static_cast<long>(options.infarcts.size()));
  for (size_t b = 0; b < options.infarcts.size(); ++b) {
    theta.col(static_cast<long>(b)) = infarct_theta(geometry.heart, options.infarcts[b]);
  }

  // Today's default (forward Euler at its automatic step), refined by the factor, is the reference.
  ForwardConfig euler = config;
  euler.time.reaction_substeps = 1;
  const double default_dt_ms = choose_time_step(prepared, euler) * config.model.ms_per_unit;
  ForwardConfig fine = euler;
  fine.time.dt_ms = default_dt_ms / options.reference_factor;
  spdlog::info("reference: forward Euler, float64, dt {:.6g} ms ({}× below the default {:.6g} ms), {} fields on {} nodes",
               fine.time.dt_ms, options.reference_factor, default_dt_ms, theta.cols(), geometry.heart.size());
  // The CPU backend in float64 is the oracle, whichever device the schemes run on.
  const Run reference = simulate(cpu_device(), make_problem(geometry.heart, prepared, fine), theta, Precision::Float64);
  const std::vector<Precision> precisions = capabilities_of(device).simulator_precisions;

  std::printf("# cardiobo bench integrator: %s, %ld nodes, %ld fields (%s), %.0f ms; reference dt %.6g ms (%ld steps, %.1f s)\n",
              options.heart_file.c_str(), geometry.heart.size(), static_cast<long>(theta.cols()),
              fmt::format("{}", fmt::join(options.infarcts, "; ")).c_str(), config.time.duration_ms, fine.time.dt_ms,
              reference.steps, reference.seconds);
  std::printf("substeps\tsafety\tprecision\tdt_ms\tsteps\twall_s\tspeedup\tactivation_max_ms\tactivation_mean_ms\t"
              "activation_over_bound\trepolarisation_max_ms\tecg_rel_l2_percent\tunmatched\twithin_bounds\n");
  double baseline_seconds[2] = {0.0, 0.0};
  for (const Scheme& scheme : schemes) {
    ForwardConfig scheme_config = config;
    scheme_config.time.reaction_substeps = scheme.substeps;
    scheme_config.time.safety = scheme.safety;
    const SimulationProblem problem = make_problem(geometry.heart, prepared, scheme_config);
    for (const Precision precision : precisions) {
      const int p = precision == Precision::Float64 ? 0 : 1;
      const Run run = simulate(device, problem, theta, precision);
      if (baseline_seconds[p] == 0.0) baseline_seconds[p] = run.seconds;
      const Errors e = compare(run.result, reference.result, config.model.ms_per_unit, config.time.duration_ms);
      const bool within = e.unmatched == 0 && e.activation_ms <= kActivationBoundMs &&
                          e.repolarisation_ms <= kRepolarisationBoundMs && e.ecg_percent <= kEcgBoundPercent;
      std::printf("%ld\t%.2f\t%s\t%.6g\t%ld\t%.3f\t%.2f\t%.3f\t%.3f\t%ld\t%.3f\t%.3f\t%ld\t%s\n", scheme.substeps,
                  scheme.safety, p == 0 ? "float64" : "float32", run.dt_ms, run.steps, run.seconds,
                  baseline_seconds[p] / run.seconds, e.activation_ms, e.activation_mean_ms, e.activation_over,
                  e.repolarisation_ms, e.ecg_percent, e.unmatched, within ? "yes" : "no");
      std::fflush(stdout);
    }
  }
  std::printf("errors: the largest over nodes and fields against the reference (activation also its mean and the "
              "node-fields over the bound); bounds: activation %.1f ms, repolarisation %.1f ms, ECG relative L2 %.1f %%.\n",
              kActivationBoundMs, kRepolarisationBoundMs, kEcgBoundPercent);
  std::printf("speedup: wall time of the first scheme listed, in the same precision, over this one's.\n");
  return 0;
}

}  // namespace

Runner add_bench_integrator(CLI::App& bench, Runner others) {
  auto options = std::make_shared<BenchIntegratorOptions>();
  CLI::App* command = bench.add_subcommand(
      "integrator", "Time integrator: accuracy against a fine reference and wall time per scheme, on a prepared heart");
  add_forward_model_options(*command, options->common);
  command->add_option("heart", options->heart_file, "Prepared heart file (`cardiobo prepare`)")->required();
  command->add_option("--infarct", options->infarcts, "θ fields, as for simulate (default: healthy and two infarcts)")
      ->capture_default_str();
  command->add_option("--schemes", options->schemes,
                      "SUBSTEPS@SAFETY: reaction sub-steps per step and the fraction of the stability limit the "
                      "step may take (time.reaction_substeps, time.safety)")
      ->capture_default_str();
  command->add_option("--reference-factor", options->reference_factor,
                      "The reference's step is the default forward-Euler step divided by this")
      ->capture_default_str();
  return when_parsed(command, [options](const Device& device) { return run_bench_integrator(*options, device); },
                     std::move(others));
}

}  // namespace cardiobo::app
