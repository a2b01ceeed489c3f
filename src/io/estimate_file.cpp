// The result and checkpoint files of `cardiobo estimate` (docs/file-formats.md, cardiobo.estimate
// and cardiobo.estimate-checkpoint).

#include "cardiobo/io/estimate_file.hpp"

#include <fmt/format.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/hash.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "cardiobo/io/xdmf.hpp"
#include "io/uncertainty_group.hpp"

namespace cardiobo {

namespace {

// 64-bit checksums are stored as hash_text, "0x" + 16 hex digits: HDF5 attributes here are
// signed int64 (the convention of io/heart_identity.hpp).
std::uint64_t parse_hex64(const h5::File& file, const std::string& object, const std::string& name) {
  const std::string text = file.attribute_string(object, name);
  std::uint64_t value = 0;
  char rest = 0;
  if (text.size() != 18 || std::sscanf(text.c_str(), "0x%" SCNx64 "%c", &value, &rest) != 1) {
    throw FileError(file.name() + ": " + object + "@" + name + ": expected 0x and 16 hex digits, found \"" + text + "\"");
  }
  return value;
}

void write_options(h5::File& file, const EstimateOptions& options, long initial_points) {
  file.create_group("/options");
  file.set_attribute("/options", "acquisition", acquisition_kind_name(options.acquisition));
  file.set_attribute("/options", "budget", static_cast<std::int64_t>(options.budget));
  file.set_attribute("/options", "initial_points", static_cast<std::int64_t>(initial_points));
  file.set_attribute("/options", "batch_size", static_cast<std::int64_t>(options.batch_size));
  // The seed as text: a uint64 seed need not fit the signed int64 attribute.
  file.set_attribute("/options", "seed", std::to_string(options.seed));
  file.set_attribute("/options", "initial_design", std::string("post1"));
  file.set_attribute("/options", "box_half_width", kLatentBoxHalfWidth);
  file.set_attribute("/options", "gp_refit_every", static_cast<std::int64_t>(options.gp_refit_every));
  file.set_attribute("/options", "gp_random_starts", static_cast<std::int64_t>(options.gp_random_starts));
  file.set_attribute("/options", "gp_noise_min", options.gp_noise_min);
  file.set_attribute("/options", "theta_decoding", to_string(options.decoding));
}

EstimateOptions read_options(const h5::File& file) {
  EstimateOptions options;
  options.acquisition = parse_acquisition_kind(file.attribute_string("/options", "acquisition"));
  options.budget = file.attribute_int("/options", "budget");
  options.initial_points = file.attribute_int("/options", "initial_points");
  options.batch_size = file.attribute_int("/options", "batch_size");
  // Files written before the GP fit's options were recorded ran with the defaults.
  if (file.has_attribute("/options", "gp_refit_every")) {
    options.gp_refit_every = file.attribute_int("/options", "gp_refit_every");
    options.gp_random_starts = file.attribute_int("/options", "gp_random_starts");
    options.gp_noise_min = file.attribute_double("/options", "gp_noise_min");
  }
  // Files written before the decoding was an option decoded the mean.
  if (file.has_attribute("/options", "theta_decoding")) {
    try {
      options.decoding = parse_theta_decoding(file.attribute_string("/options", "theta_decoding"));
    } catch (const InputError& error) {
      throw FileError(file.name() + ": /options@theta_decoding: " + error.what());
    }
  }
  const std::string seed = file.attribute_string("/options", "seed");
  try {
    size_t used = 0;
    options.seed = std::stoull(seed, &used);
    if (used != seed.size()) throw std::invalid_argument(seed);
  } catch (const std::exception&) {
    throw FileError(file.name() + ": /options@seed: not an unsigned integer: \"" + seed + "\"");
  }
  return options;
}

void write_inputs(h5::File& file, const EstimateInputs& inputs) {
  file.create_group("/inputs");
  file.set_attribute("/inputs", "heart_file", inputs.heart_file);
  file.set_attribute("/inputs", "vae_file", inputs.vae_file);
  file.set_attribute("/inputs", "ecg_file", inputs.ecg_file);
  file.set_attribute("/inputs", "truth_file", inputs.truth_file);
  file.set_attribute("/inputs", "vae_checksum", hash_text(inputs.vae_checksum));
  file.set_attribute("/inputs", "measurement_checksum", hash_text(inputs.measurement_checksum));
  file.set_attribute("/inputs", "latent_dimension", static_cast<std::int64_t>(inputs.latent_dimension));
  file.set_attribute("/inputs", "forward_config", inputs.forward_config_yaml);
  write_heart_identity(file, inputs.heart);
}

EstimateInputs read_inputs(const h5::File& file) {
  EstimateInputs inputs;
  inputs.heart_file = file.attribute_string("/inputs", "heart_file");
  inputs.vae_file = file.attribute_string("/inputs", "vae_file");
  inputs.ecg_file = file.attribute_string("/inputs", "ecg_file");
  inputs.truth_file = file.attribute_string("/inputs", "truth_file");
  inputs.vae_checksum = parse_hex64(file, "/inputs", "vae_checksum");
  inputs.measurement_checksum = parse_hex64(file, "/inputs", "measurement_checksum");
  inputs.latent_dimension = file.attribute_int("/inputs", "latent_dimension");
  inputs.forward_config_yaml = file.attribute_string("/inputs", "forward_config");
  inputs.heart = read_heart_identity(file);
  return inputs;
}

void write_times(h5::File& file, const std::string& group, const EstimateTimes& times) {
  file.set_attribute(group, "seconds_simulation", times.simulation_s);
  file.set_attribute(group, "seconds_decode", times.decode_s);
  file.set_attribute(group, "seconds_propose", times.propose_s);
  file.set_attribute(group, "seconds_io", times.io_s);
  file.set_attribute(group, "seconds_total", times.total_s);
}

EstimateTimes read_times(const h5::File& file, const std::string& group) {
  EstimateTimes times;
  times.simulation_s = file.attribute_double(group, "seconds_simulation");
  times.decode_s = file.attribute_double(group, "seconds_decode");
  times.propose_s = file.attribute_double(group, "seconds_propose");
  times.io_s = file.attribute_double(group, "seconds_io");
  times.total_s = file.attribute_double(group, "seconds_total");
  return times;
}

/// The trace: points, values, iterations, hyperparameters and the θ summaries.
void write_trace(h5::File& file, const BayesOptState& state, const std::vector<ThetaSummary>& summaries) {
  const long n = state.evaluations();
  file.create_group("/trace");
  file.set_attribute("/trace", "iterations", static_cast<std::int64_t>(state.iterations));
  file.set_attribute("/trace", "dimension", static_cast<std::int64_t>(state.points.cols()));
  file.write_matrix("/trace/points", state.points);
  file.write("/trace/values", std::vector<double>(state.values.data(), state.values.data() + n));
  file.set_attribute("/trace/values", "definition", std::string("f(z) = -||Y_meas - Y(theta(z))||_F^2, mV^2"));
  std::vector<std::int64_t> iteration(state.point_iteration.begin(), state.point_iteration.end());
  file.write("/trace/iteration", iteration);
  file.write_matrix("/trace/hyperparameters", state.hyperparameters);
  file.set_attribute("/trace/hyperparameters", "layout",
                     std::string("one row per iteration: log s^2, log l_1..l_d, log sigma_n^2 (standardised y); "
                                 "NaN for the initial design"));
  std::vector<double> fraction, mean, threshold, best;
  double running = -std::numeric_limits<double>::infinity();
  for (long i = 0; i < n; ++i) {
    fraction.push_back(summaries[static_cast<size_t>(i)].infarct_fraction);
    mean.push_back(summaries[static_cast<size_t>(i)].mean_theta);
    threshold.push_back(summaries[static_cast<size_t>(i)].threshold);
    running = std::max(running, state.values(i));
    best.push_back(running);
  }
  file.write("/trace/infarct_fraction", fraction);
  file.write("/trace/mean_theta", mean);
  file.write("/trace/otsu_threshold", threshold);
  file.write("/trace/best_value", best);
}

void read_trace(const h5::File& file, BayesOptState& state, std::vector<ThetaSummary>& summaries, long d) {
  if (file.attribute_int("/trace", "dimension") != d) {
    throw FileError(file.name() + ": /trace@dimension: " + std::to_string(file.attribute_int("/trace", "dimension")) +
                    ", /inputs@latent_dimension " + std::to_string(d));
  }
  state.iterations = file.attribute_int("/trace", "iterations");
  if (state.iterations < 0) {
    throw FileError(file.name() + ": /trace@iterations: " + std::to_string(state.iterations) + " is negative");
  }
  const std::vector<double> values = file.read_vector<double>("/trace/values", -1);
  const long n = static_cast<long>(values.size());
  state.values = Eigen::Map<const Eigen::VectorXd>(values.data(), n);
  state.points = file.read_matrix<double>("/trace/points", n, d);
  // The search box [−w, w]^d (estimate.hpp): a point outside it, or not finite, was not proposed
  // by the optimiser; resuming from it would fit the GP to garbage.
  for (long i = 0; i < n; ++i) {
    for (long k = 0; k < d; ++k) {
      const double z = state.points(i, k);
      if (!(std::abs(z) <= kLatentBoxHalfWidth)) {
        throw FileError(fmt::format("{}: /trace/points: evaluation {}, z_{} = {} lies outside the search box [−{:g}, {:g}]",
                                    file.name(), i, k + 1, z, kLatentBoxHalfWidth, kLatentBoxHalfWidth));
      }
    }
  }
  const std::vector<std::int64_t> iteration = file.read_vector<std::int64_t>("/trace/iteration", n);
  for (long i = 0; i < n; ++i) {
    const std::int64_t it = iteration[static_cast<size_t>(i)];
    // Point i was proposed by an iteration that has run (0 the initial design), in order.
    if (it < 0 || it >= state.iterations || (i > 0 && it < iteration[static_cast<size_t>(i) - 1])) {
      throw FileError(fmt::format("{}: /trace/iteration: evaluation {} is from iteration {}, the trace has {} "
                                  "iterations and runs in order",
                                  file.name(), i, it, state.iterations));
    }
  }
  state.point_iteration.assign(iteration.begin(), iteration.end());
  state.hyperparameters = file.read_matrix<double>("/trace/hyperparameters", state.iterations, d + 2);
  const std::vector<double> fraction = file.read_vector<double>("/trace/infarct_fraction", n);
  const std::vector<double> mean = file.read_vector<double>("/trace/mean_theta", n);
  const std::vector<double> threshold = file.read_vector<double>("/trace/otsu_threshold", n);
  summaries.resize(static_cast<size_t>(n));
  for (long i = 0; i < n; ++i) {
    if (!std::isfinite(values[static_cast<size_t>(i)])) {
      throw FileError(file.name() + ": /trace/values: evaluation " + std::to_string(i) + " is not finite");
    }
    summaries[static_cast<size_t>(i)] = {fraction[static_cast<size_t>(i)], mean[static_cast<size_t>(i)],
                                         threshold[static_cast<size_t>(i)]};
  }
}

}  // namespace

void write_estimate_checkpoint(const std::string& path, const EstimateCheckpoint& checkpoint) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kEstimateCheckpointSchema, kEstimateSchemaVersion, checkpoint.inputs.forward_config_yaml,
                   checkpoint.options.seed);
    write_options(file, checkpoint.options, checkpoint.options.initial_points);
    write_inputs(file, checkpoint.inputs);
    write_trace(file, checkpoint.state, checkpoint.summaries);
    const Eigen::VectorXd& best = checkpoint.best_theta;
    file.write("/best_theta", std::vector<double>(best.data(), best.data() + best.size()));
    file.create_group("/times");
    write_times(file, "/times", checkpoint.times);
    file.close();
  }
  output.commit();
}

EstimateCheckpoint read_estimate_checkpoint(const std::string& path) {
  const h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kEstimateCheckpointSchema, kEstimateSchemaVersion);
  EstimateCheckpoint checkpoint;
  checkpoint.options = read_options(file);
  checkpoint.inputs = read_inputs(file);
  read_trace(file, checkpoint.state, checkpoint.summaries, checkpoint.inputs.latent_dimension);
  const std::vector<double> best = file.read_vector<double>("/best_theta", checkpoint.inputs.heart.nodes);
  checkpoint.best_theta = Eigen::Map<const Eigen::VectorXd>(best.data(), static_cast<long>(best.size()));
  checkpoint.times = read_times(file, "/times");
  return checkpoint;
}

void require_same_estimation(const std::string& path, const EstimateCheckpoint& found, const EstimateOptions& options,
                             const EstimateInputs& inputs) {
  auto refuse = [&](const std::string& field, const std::string& was, const std::string& now) {
    throw InputError(path + ": " + field + ": checkpoint made with " + was + ", this run has " + now +
                     "; resume with the same inputs and options, or start afresh without --resume");
  };
  const EstimateOptions& a = found.options;
  if (a.acquisition != options.acquisition) {
    refuse("/options@acquisition", acquisition_kind_name(a.acquisition), acquisition_kind_name(options.acquisition));
  }
  if (a.initial_points != options.initial_points) {
    refuse("/options@initial_points", std::to_string(a.initial_points), std::to_string(options.initial_points));
  }
  if (a.batch_size != options.batch_size) {
    refuse("/options@batch_size", std::to_string(a.batch_size), std::to_string(options.batch_size));
  }
  if (a.seed != options.seed) refuse("/options@seed", std::to_string(a.seed), std::to_string(options.seed));
  if (a.gp_refit_every != options.gp_refit_every) {
    refuse("/options@gp_refit_every", std::to_string(a.gp_refit_every), std::to_string(options.gp_refit_every));
  }
  if (a.gp_random_starts != options.gp_random_starts) {
    refuse("/options@gp_random_starts", std::to_string(a.gp_random_starts), std::to_string(options.gp_random_starts));
  }
  if (a.gp_noise_min != options.gp_noise_min) {
    refuse("/options@gp_noise_min", fmt::format("{:g}", a.gp_noise_min), fmt::format("{:g}", options.gp_noise_min));
  }
  if (to_string(a.decoding) != to_string(options.decoding)) {
    refuse("/options@theta_decoding", to_string(a.decoding), to_string(options.decoding));
  }
  if (found.state.evaluations() > options.budget) {
    refuse("/trace/values", std::to_string(found.state.evaluations()) + " evaluations done",
           "--budget " + std::to_string(options.budget));
  }
  const EstimateInputs& b = found.inputs;
  if (b.heart != inputs.heart) refuse("/meta@heart_checksum", b.heart.describe(), inputs.heart.describe());
  if (b.vae_checksum != inputs.vae_checksum) {
    refuse("/inputs@vae_checksum", "VAE " + hash_text(b.vae_checksum), "VAE " + hash_text(inputs.vae_checksum));
  }
  if (b.measurement_checksum != inputs.measurement_checksum) {
    refuse("/inputs@measurement_checksum", "ECG " + hash_text(b.measurement_checksum),
           "ECG " + hash_text(inputs.measurement_checksum));
  }
  if (b.latent_dimension != inputs.latent_dimension) {
    refuse("/inputs@latent_dimension", std::to_string(b.latent_dimension), std::to_string(inputs.latent_dimension));
  }
  if (b.forward_config_yaml != inputs.forward_config_yaml) {
    refuse("/inputs@forward_config", "another forward-model config", "this one (compare --config/--set)");
  }
}

void write_estimate(const std::string& path, const Geometry& geometry, const EstimateResult& result) {
  const long n = geometry.heart.size();
  AtomicOutput output(path);
  XdmfWriter xdmf(std::filesystem::path(path).filename().string());
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kEstimateSchema, kEstimateSchemaVersion, result.inputs.forward_config_yaml,
                   result.options.seed);
    file.set_attribute("/meta", "heart", geometry.name);
    file.set_attribute("/meta", "simulator", result.simulator);
    file.set_attribute("/meta", "decoder", result.decoder);
    file.set_attribute("/meta", "ranks", static_cast<std::int64_t>(result.ranks));
    write_options(file, result.options, result.initial_points);
    write_inputs(file, result.inputs);
    write_heart_grid(file, xdmf, geometry.heart);
    write_trace(file, result.state, result.summaries);

    file.write("/best/z", std::vector<double>(result.best_z.data(), result.best_z.data() + result.best_z.size()));
    file.set_attribute("/best", "value", result.best_value);
    file.set_attribute("/best", "evaluation", static_cast<std::int64_t>(result.state.best_index()));
    const ThetaSummary summary = summarise_theta(result.best_theta);
    file.write("/best/theta", std::vector<double>(result.best_theta.data(), result.best_theta.data() + n));
    std::vector<std::uint8_t> mask(static_cast<size_t>(n));
    for (long i = 0; i < n; ++i) mask[static_cast<size_t>(i)] = result.best_theta(i) >= summary.threshold ? 1 : 0;
    file.write("/best/infarct", mask);
    file.set_attribute("/best", "otsu_threshold", summary.threshold);
    file.set_attribute("/best", "infarct_fraction", summary.infarct_fraction);
    xdmf.add_attribute("heart", "theta_estimate", "/best/theta", XdmfNumber::Float64);
    xdmf.add_attribute("heart", "infarct_estimate", "/best/infarct", XdmfNumber::UInt8);
    if (result.truth) {
      file.write("/truth/theta", std::vector<double>(result.truth->data(), result.truth->data() + n));
      xdmf.add_attribute("heart", "theta_truth", "/truth/theta", XdmfNumber::Float64);
    }

    if (result.uncertainty) {
      write_uncertainty_group(file, "/uncertainty", *result.uncertainty);
      xdmf.add_attribute("heart", "infarct_probability", "/uncertainty/infarct_probability", XdmfNumber::Float64);
      if (result.uncertainty->calibrated_probability.size() > 0) {
        xdmf.add_attribute("heart", "infarct_probability_calibrated", "/uncertainty/infarct_probability_calibrated",
                           XdmfNumber::Float64);
      }
    }

    file.create_group("/metrics");
    file.set_attribute("/metrics", "evaluations", static_cast<std::int64_t>(result.state.evaluations()));
    file.set_attribute("/metrics", "iterations", static_cast<std::int64_t>(result.state.iterations));
    file.set_attribute("/metrics", "best_value", result.best_value);
    if (result.metrics) {
      file.set_attribute("/metrics", "rmse", result.metrics->rmse);
      file.set_attribute("/metrics", "dice", result.metrics->dice);
      file.set_attribute("/metrics", "truth_infarct_fraction", result.metrics->truth_infarct_fraction);
      file.set_attribute("/metrics", "estimate_infarct_fraction", result.metrics->estimate_infarct_fraction);
      file.set_attribute("/metrics", "truth_threshold", kTruthInfarctThreshold);
    }
    write_times(file, "/metrics", result.times);
    file.close();
  }
  xdmf.write(std::filesystem::path(path).replace_extension(".xdmf").string());
  output.commit();
}

}  // namespace cardiobo
