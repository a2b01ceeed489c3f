// cardiobo estimate: reads the heart, VAE, ECG and options on every rank, runs the library's
// estimation (run_estimation, estimate.hpp: one task of the estimation driver every study uses) on
// every rank with the ranks sharing each batch's simulations, rank 0 writing the checkpoint file,
// and writes the result (trace, best θ, metrics against a known θ) as an estimate file + XDMF.
// docs/estimate.md describes the command.

#include <spdlog/spdlog.h>

#include <chrono>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/forward/ecg_import.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/forward/rank_shared_simulator.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/estimate_file.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/recalibration_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/io/vae_file.hpp"
#include "cardiobo/support/progress.hpp"

namespace cardiobo::app {

namespace {

struct EstimateCommandOptions {
  CommonOptions common;
  std::string heart_file, vae_file, ecg_file, truth_file, output;
  std::string acquisition = "ei-post1";
  std::string theta_decoding = "mean";
  EstimateOptions estimate;  ///< the flags' values; the acquisition parsed and n0 resolved at set-up
  bool resume = false;
  bool uncertainty = true;
  double posterior_temperature = kDefaultPosteriorTemperature;
  std::string calibration_file;  ///< --calibration; empty: P(infarct) as the posterior gives it
};

std::string checkpoint_path(const std::string& output) { return output + ".checkpoint.h5"; }

/// derive_seed purpose of the posterior sampler's chain.
constexpr std::uint64_t kUncertaintySeedPurpose = 0x554e43;

/// Everything every rank reads and builds before the optimisation starts.
struct Setup {
  EstimationPlan plan;
  Geometry geometry;
  VaeNormalisation normalisation;
  MatrixRM measured;  ///< T × L, mV
  std::unique_ptr<VaeEngine> decoder;
  std::optional<RecalibrationFile> calibration;  ///< --calibration's map
  std::unique_ptr<EnsembleSimulator> simulator;  ///< this rank's own
  std::optional<EstimateCheckpoint> checkpoint;  ///< --resume: rank 0's read, the others' sent (share_checkpoint)
};

std::unique_ptr<Setup> set_up(const EstimateCommandOptions& command, const Communicator& comm, const Device& device) {
  auto setup = std::make_unique<Setup>();
  const ForwardConfig config =
      read_forward_config(load_config(command.common, overrides_of(command.common), DefaultConfig::Simulation));
  EstimateOptions& options = setup->plan.options;
  options = command.estimate;
  options.acquisition = parse_acquisition_kind(command.acquisition);
  options.decoding.binary = command.theta_decoding == "binary";
  if (options.budget < 1) throw InputError("--budget " + std::to_string(options.budget) + ": must be at least 1");
  if (options.batch_size < 1) throw InputError("--batch " + std::to_string(options.batch_size) + ": must be at least 1");
  if (options.initial_points < 0) {
    throw InputError("--initial " + std::to_string(options.initial_points) + ": must be at least 1");
  }

  if (comm.is_root()) {
    refuse_outputs_over_inputs({command.output, checkpoint_path(command.output), xdmf_beside(command.output)},
                               {command.heart_file, command.vae_file, command.ecg_file, command.truth_file,
                                command.calibration_file});
    // A bad output folder is found before the optimisation, not after it.
    const AtomicOutput probe(command.output);
    // An earlier run's checkpoint is kept unless the user says what to do with it (as train does).
    std::error_code ec;
    if (!command.resume && std::filesystem::exists(checkpoint_path(command.output), ec)) {
      throw InputError(checkpoint_path(command.output) +
                       ": a checkpoint of an earlier run exists; pass --resume to continue it, or delete it to start "
                       "afresh");
    }
  }

  if (!command.calibration_file.empty()) {
    if (!command.uncertainty) {
      throw InputError("--calibration " + command.calibration_file +
                       ": maps P(infarct), which --no-uncertainty leaves out");
    }
    setup->calibration = read_recalibration(command.calibration_file);
    const RecalibrationFile& map = *setup->calibration;
    // A map of FS's or FH's certain 0/1 says nothing about a posterior's levels.
    if (map.method_options.rfind("kind=bo-vae", 0) != 0) {
      throw InputError(command.calibration_file + ": /recalibration@method_options: \"" + map.method_options +
                       "\" is not a BO-VAE method's; the map is of point estimates");
    }
    const bool binary_map = map.method_options.find("theta_decoding=binary") != std::string::npos;
    if (binary_map != (command.theta_decoding == "binary") || map.temperature != command.posterior_temperature) {
      spdlog::warn("--calibration {}: fitted on {} (posterior temperature {}), this estimate decodes {} at {}: the "
                   "map may not fit its P(infarct)",
                   command.calibration_file, map.method_options, map.temperature, command.theta_decoding,
                   command.posterior_temperature);
    }
    spdlog::info("P(infarct) will be recalibrated by {}: method {} ({}), {} cases", command.calibration_file,
                 map.method, map.method_options, map.cases);
  }
  setup->geometry = read_geometry(command.heart_file);
  const Geometry& geometry = setup->geometry;
  const PreparedHeart prepared = read_prepared(command.heart_file);
  const HeartIdentity heart = heart_identity(geometry.heart);
  const VaeFile vae = read_vae_file(command.vae_file);
  require_same_heart(command.vae_file, vae, heart);
  if (!vae.priors) {
    throw InputError(command.vae_file + ": /priors: missing (a training checkpoint); finish `cardiobo train` first");
  }
  const long d = vae.state.architecture.latent;
  if (options.initial_points == 0) options.initial_points = default_initial_points(d);
  if (options.budget < options.initial_points) {
    throw InputError("--budget " + std::to_string(options.budget) + ": smaller than the initial design of " +
                     std::to_string(options.initial_points) + " points (--initial)");
  }
  const Measurement measurement = read_measurement(command.ecg_file);
  SimulationProblem problem = make_problem(geometry.heart, prepared, config);
  // A recording of some of the electrodes (ecg import) is fitted by the model of those electrodes.
  problem.transfer = restrict_transfer(
      problem.transfer, measured_electrodes(measurement.electrode_names, geometry.electrodes.names, command.ecg_file));
  if (problem.leads() < geometry.electrodes.size()) {
    spdlog::info("{}: fitting {} of the torso's {} electrodes", command.ecg_file, problem.leads(),
                 geometry.electrodes.size());
  }
  check_measurement_sampling(measurement, command.ecg_file, problem.leads(), recorded_times_ms(problem));

  if (!command.truth_file.empty()) {
    const MatrixRM theta = read_theta(command.truth_file, heart);
    if (theta.cols() != 1) {
      throw InputError(command.truth_file + ": /theta: one field expected, found " + std::to_string(theta.cols()));
    }
    setup->plan.truth = theta.col(0);
  } else if (measurement.truth_theta) {
    if (measurement.heart == heart) {
      setup->plan.truth = *measurement.truth_theta;
    } else {
      spdlog::warn("{}: synthesised on another heart ({}); its truth θ is not compared", command.ecg_file,
                   measurement.heart.describe());
    }
  }

  setup->plan.bo = make_estimate_bayes_opt_options(options, *vae.priors, d);

  EstimateInputs& inputs = setup->plan.inputs;
  inputs.heart_file = command.heart_file;
  inputs.vae_file = command.vae_file;
  inputs.ecg_file = command.ecg_file;
  inputs.truth_file = command.truth_file;
  inputs.heart = heart;
  inputs.vae_checksum = fnv1a64(vae.state.parameters.data(), vae.state.parameters.size() * sizeof(float));
  inputs.measurement_checksum = fnv1a64(measurement.ecg.data(), static_cast<size_t>(measurement.ecg.size()) * sizeof(double));
  inputs.forward_config_yaml = to_yaml(config);
  inputs.latent_dimension = d;

  if (comm.is_root() && command.resume) {
    const std::string path = checkpoint_path(command.output);
    if (std::filesystem::exists(path)) {
      setup->checkpoint = read_estimate_checkpoint(path);
      require_same_estimation(path, *setup->checkpoint, options, inputs);
    } else if (std::filesystem::exists(command.output)) {
      // A finished estimate whose checkpoint is gone cannot be continued, and starting afresh
      // would replace it.
      throw FileError(path + ": no checkpoint to resume " + command.output +
                      " from; run without --resume to estimate afresh");
    } else {
      // Killed before its first checkpoint: the same command, requeued with --resume, starts.
      spdlog::info("no checkpoint at {}: starting afresh", path);
    }
  }

  // Each rank simulates its share on its own device (main resolved rank % device count).
  setup->decoder = make_vae_engine(device, vae.state.architecture, Precision::Float32, vae.adam);
  setup->decoder->set_parameters(vae.state.parameters);
  setup->simulator = make_ensemble_simulator(device, problem, Precision::Float32);
  setup->normalisation = vae.state.normalisation;
  setup->measured = measurement.ecg;
  return setup;
}

/// Set-up on every rank; all ranks learn whether any failed, so none waits for a batch that never comes.
std::unique_ptr<Setup> set_up_everywhere(const EstimateCommandOptions& command, const Communicator& comm,
                                         const Device& device) {
  std::unique_ptr<Setup> setup;
  std::exception_ptr failure;
  try {
    setup = set_up(command, comm, device);
  } catch (...) {
    failure = std::current_exception();
  }
  std::vector<double> failed = {comm.is_root() && failure ? 1.0 : 0.0, !comm.is_root() && failure ? 1.0 : 0.0};
  comm.sum(failed);
  if (comm.is_root()) {
    if (failure) std::rethrow_exception(failure);
    if (failed[1] > 0.0) throw ReportedOnAnotherRank("estimate: set-up failed on another rank");
  } else if (failure) {
    // Rank 0 reports a failure every rank shares (the same bad file); only a rank's own is printed here.
    if (failed[0] > 0.0) return nullptr;
    try {
      std::rethrow_exception(failure);
    } catch (const std::exception& e) {
      report_rank_error(comm.rank(), e.what());
    }
    return nullptr;
  } else if (failed[0] + failed[1] > 0.0) {
    return nullptr;
  }
  return setup;
}

/// Rank 0's checkpoint to every rank: each runs the same estimator, so each replays the same
/// evaluations from the BO state and carries the same θ summaries (the times stay on rank 0).
void share_checkpoint(const Communicator& comm, std::optional<EstimateCheckpoint>& checkpoint, long dimension) {
  if (comm.size() == 1) return;
  std::vector<double> header = {0.0, 0.0, 0.0};
  if (comm.is_root() && checkpoint) {
    header = {1.0, static_cast<double>(checkpoint->state.evaluations()), static_cast<double>(checkpoint->state.iterations)};
  }
  comm.broadcast(header);
  if (header[0] == 0.0) return;
  const long n = static_cast<long>(header[1]), iterations = static_cast<long>(header[2]), width = dimension + 2;
  std::vector<double> payload(static_cast<size_t>(n * (dimension + 5) + iterations * width));
  if (comm.is_root()) {
    const BayesOptState& s = checkpoint->state;
    payload.assign(s.points.data(), s.points.data() + n * dimension);
    payload.insert(payload.end(), s.values.data(), s.values.data() + n);
    for (long i : s.point_iteration) payload.push_back(static_cast<double>(i));
    payload.insert(payload.end(), s.hyperparameters.data(), s.hyperparameters.data() + iterations * width);
    for (const ThetaSummary& summary : checkpoint->summaries) {
      payload.insert(payload.end(), {summary.infarct_fraction, summary.mean_theta, summary.threshold});
    }
  }
  comm.broadcast(payload);
  if (comm.is_root()) return;
  checkpoint.emplace();
  BayesOptState& s = checkpoint->state;
  const double* at = payload.data();
  s.points = Eigen::Map<const MatrixRM>(at, n, dimension);
  at += n * dimension;
  s.values = Eigen::Map<const Eigen::VectorXd>(at, n);
  at += n;
  for (long i = 0; i < n; ++i) s.point_iteration.push_back(static_cast<long>(*at++));
  s.hyperparameters = Eigen::Map<const MatrixRM>(at, iterations, width);
  at += iterations * width;
  s.iterations = iterations;
  for (long i = 0; i < n; ++i, at += 3) checkpoint->summaries.push_back({at[0], at[1], at[2]});
}

int run_estimate(const EstimateCommandOptions& command, const Device& device) {
  const auto start = std::chrono::steady_clock::now();
  const Communicator comm = Communicator::world();
  std::unique_ptr<Setup> setup = set_up_everywhere(command, comm, device);
  if (!setup) return 1;
  const EstimationPlan& plan = setup->plan;
  const EstimateOptions& options = plan.options;
  const long d = plan.bo.box.dimension();
  share_checkpoint(comm, setup->checkpoint, d);
  // Every rank runs the same estimator; each simulates its share of every batch.
  const std::unique_ptr<EnsembleSimulator> simulator = make_rank_shared_simulator(comm, *setup->simulator);
  if (setup->checkpoint) {
    spdlog::info("resuming from {}: {} evaluations in {} iterations done", checkpoint_path(command.output),
                 setup->checkpoint->state.evaluations(), setup->checkpoint->state.iterations);
  }
  spdlog::info("estimating θ on {} nodes from {} ({} samples × {} leads): d = {}, {}, budget {}, n0 {}, q {}, {} rank(s); "
               "simulator {}, decoder {}",
               setup->geometry.heart.size(), command.ecg_file, setup->measured.rows(), setup->measured.cols(), d,
               acquisition_kind_name(options.acquisition), options.budget, plan.bo.initial_points, options.batch_size,
               comm.size(), setup->simulator->description(), setup->decoder->description());

  const std::string checkpoint_file = checkpoint_path(command.output);
  EstimateResult result = run_estimation(plan, *setup->decoder, setup->normalisation, *simulator, setup->measured,
                                         setup->checkpoint, [&](const EstimateCheckpoint& checkpoint) {
                                           if (comm.is_root()) write_estimate_checkpoint(checkpoint_file, checkpoint);
                                         });
  if (!comm.is_root()) return 0;
  if (setup->calibration && result.state.evaluations() < 2) {
    spdlog::warn("--calibration {}: {} evaluation(s) give no posterior, so no P(infarct) to recalibrate",
                 command.calibration_file, result.state.evaluations());
  }
  if (command.uncertainty && result.state.evaluations() >= 2) {
    // The residual of the best fit sets the likelihood's scale and its effective sample count.
    const auto began = std::chrono::steady_clock::now();
    // Rank 0's own simulator: the other ranks have finished.
    const SimulationResult best = setup->simulator->run(MatrixRM(result.best_theta));
    LatentUncertaintyOptions uncertainty;
    uncertainty.chain.seed = derive_seed(options.seed, kUncertaintySeedPurpose);
    uncertainty.temperature = command.posterior_temperature;
    VaeEngine& decoder = *setup->decoder;
    const VaeNormalisation& normalisation = setup->normalisation;
    result.uncertainty = latent_uncertainty(
        result.state.points, result.state.values, setup->measured - best.ecg_of(0),
        [&decoder, &normalisation, &options](const MatrixRM& z) {
          return decode_theta(decoder, normalisation, z, options.decoding);
        },
        uncertainty);
    if (const std::optional<RecalibrationFile>& calibration = setup->calibration) {
      result.uncertainty->calibrated_probability = calibration->map.apply(result.uncertainty->infarct_probability);
      result.uncertainty->calibration = command.calibration_file + " (method " + calibration->method + ": " +
                                        calibration->method_options + "; " + std::to_string(calibration->cases) +
                                        " cases)";
    }
    spdlog::info("uncertainty: P(infarct) from {} posterior samples (n_eff {:.0f}, acceptance {:.2f}) in {:.1f} s",
                 result.uncertainty->samples, result.uncertainty->effective_samples, result.uncertainty->acceptance,
                 seconds_since(began));
  }
  result.ranks = comm.size();
  result.simulator = setup->simulator->description();
  result.decoder = setup->decoder->description();
  const double earlier_total_s = setup->checkpoint ? setup->checkpoint->times.total_s : 0.0;
  const auto mark = std::chrono::steady_clock::now();
  result.times.total_s = earlier_total_s + seconds_since(start);
  write_estimate(command.output, setup->geometry, result);
  result.times.io_s += seconds_since(mark);
  result.times.total_s = earlier_total_s + seconds_since(start);

  spdlog::info("best f = {:.6g} after {} evaluations at z = [{:.4f}]; estimated infarct {:.1f}% of nodes",
               result.best_value, result.state.evaluations(),
               fmt::join(result.best_z.data(), result.best_z.data() + d, ", "),
               100.0 * summarise_theta(result.best_theta).infarct_fraction);
  if (result.metrics) {
    spdlog::info("against the truth ({:.1f}% infarct): RMSE {:.4f}, Dice {:.3f}",
                 100.0 * result.metrics->truth_infarct_fraction, result.metrics->rmse, result.metrics->dice);
  }
  const EstimateTimes& times = result.times;
  spdlog::info("wall time {:.1f} s: simulation {:.1f} s, decoding {:.2f} s, GP fit + acquisition {:.1f} s, I/O {:.2f} s",
               times.total_s, times.simulation_s, times.decode_s, times.propose_s, times.io_s);
  spdlog::info("wrote {} (+ .xdmf)", command.output);
  return 0;
}

}  // namespace

Runner register_estimate(CLI::App& app) {
  auto options = std::make_shared<EstimateCommandOptions>();
  CLI::App* command = app.add_subcommand(
      "estimate", "Estimate θ at every heart node from a measured ECG by Bayesian optimisation in a VAE's latent space");
  add_forward_model_options(*command, options->common);
  command->add_option("heart", options->heart_file, "Prepared heart file (`cardiobo prepare`)")->required();
  command->add_option("vae", options->vae_file, "VAE file of this heart (`cardiobo train`)")->required();
  command->add_option("--ecg", options->ecg_file, "Measured ECG (schema cardiobo.ecg, e.g. from `cardiobo synth`)")
      ->required();
  command->add_option("--truth", options->truth_file,
                      "θ file (one field) to compare with; default: the measurement's own truth θ when synthetic");
  command->add_option("-o,--output", options->output, "Estimate file to write (HDF5), e.g. est.h5")->required();
  command->add_option("--acquisition", options->acquisition, "ei, ei-iso, ei-post1 or ei-postK")
      ->check(CLI::IsMember({"ei", "ei-iso", "ei-post1", "ei-postK"}))
      ->capture_default_str();
  command->add_option("--budget", options->estimate.budget, "Model evaluations in all, the initial design included")
      ->capture_default_str();
  command->add_option("--initial", options->estimate.initial_points,
                      "Initial design points drawn from the Post-1 prior (default 5 for d <= 2, 10 otherwise)");
  command->add_option("--batch", options->estimate.batch_size, "Proposals per iteration (Kriging believer), simulated together")
      ->capture_default_str();
  command->add_option("--seed", options->estimate.seed, "Seed of the initial design and the optimiser")->capture_default_str()->check(seed_range());
  command->add_option("--gp-refit-every", options->estimate.gp_refit_every,
                      "Fit the GP's hyperparameters from several starts every N iterations (1: after every "
                      "observation); in between, a local re-fit from the last optimum")
      ->check(CLI::Range(1L, 1'000'000L))
      ->capture_default_str();
  command->add_option("--gp-random-starts", options->estimate.gp_random_starts,
                      "Quasi-random starts of each multi-start fit, besides the default and the last fit")
      ->check(CLI::Range(0L, 1000L))
      ->capture_default_str();
  command->add_option("--gp-noise-min", options->estimate.gp_noise_min,
                      "Lower bound of the GP's noise variance σ_n² (the misfit standardised)")
      ->check(CLI::Range(1e-12, 0.05))
      ->capture_default_str();
  command->add_flag("--resume", options->resume,
                    "Continue from <output>.checkpoint.h5 (same inputs and options; --budget may grow); none yet: start afresh");
  command->add_flag("--uncertainty,!--no-uncertainty", options->uncertainty,
                    "P(infarct) per node from the posterior over z, written to /uncertainty (default: on; "
                    "one more simulation and a few seconds of sampling)");
  command->add_option("--theta-decoding", options->theta_decoding,
                      "θ from the decoder's x̂: mean (the paper's) or binary (θ_infarct where x̂ ≥ --binary-threshold)")
      ->check(CLI::IsMember({"mean", "binary"}))
      ->capture_default_str();
  command->add_option("--binary-threshold", options->estimate.decoding.threshold, "x̂ at or above which a node is infarct")
      ->check(CLI::Range(0.01, 0.99))
      ->capture_default_str();
  command->add_option("--posterior-temperature", options->posterior_temperature,
                      "T of P(infarct)'s tempered likelihood p(Y | z)^(1/T), for the decoder's and model's error "
                      "(docs/study.md, \"Uncertainty\")")
      ->check(CLI::Range(1e-3, 1e9))
      ->capture_default_str();
  command->add_option("--calibration", options->calibration_file,
                      "Recalibration file (`cardiobo calibrate`): P(infarct) through its map as well, written to "
                      "/uncertainty/infarct_probability_calibrated");
  command->footer("A checkpoint <output>.checkpoint.h5 is written after every iteration; docs/estimate.md has the\n"
                  "output schema. Under mpirun the batch's points are spread over the ranks.");
  return [options](const Device& device) { return run_estimate(*options, device); };
}

}  // namespace cardiobo::app
