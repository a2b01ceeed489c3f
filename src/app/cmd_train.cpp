// cardiobo train: the VAE (docs/vae.md) on a dataset of one heart, checkpointed after every
// epoch, then the latent priors and the held-out reconstruction Dice, into a VAE file.

#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <optional>

#include "app/app.hpp"
#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/vae_file.hpp"
#include "cardiobo/inference/metrics.hpp"

namespace cardiobo::app {

namespace {

/// Post-K components (docs/latent-priors.md; the paper: K = 10).
constexpr long kPostKComponents = 10;
constexpr long kPostKMaxIterations = 100;
/// Purpose tag for derive_seed, so that Post-K's k-means++ start draws numbers of its own rather
/// than those of the VAE's initialisation, split, shuffles or noise ("PostK" in ASCII).
constexpr std::uint64_t kPostKSeedPurpose = 0x506f73744bULL;

struct TrainCommandOptions {
  std::string heart_file, dataset_file, output;
  long latent = 2, hidden = 512, epochs = 85, batch = 128;
  std::string activation = "sigmoid", likelihood = "bernoulli";
  double validation = 0.1;
  std::uint64_t seed = 1;
  bool resume = false;
  std::string device = "auto";
  std::optional<long> max_samples;
};

void validate(const TrainCommandOptions& o) {
  auto at_least_one = [](const char* flag, long value) {
    if (value < 1) throw InputError(std::string(flag) + " " + std::to_string(value) + ": must be at least 1");
  };
  at_least_one("--latent-dim", o.latent);
  at_least_one("--hidden", o.hidden);
  at_least_one("--epochs", o.epochs);
  at_least_one("--batch", o.batch);
  if (o.max_samples) at_least_one("--max-samples", *o.max_samples);
  if (!(o.validation >= 0.0 && o.validation < 1.0)) {
    throw InputError("--validation " + fmt::format("{}", o.validation) + ": must lie in [0, 1)");
  }
}

std::string checkpoint_path(const std::string& output) { return output + ".checkpoint.h5"; }

/// A checkpoint continues only the run that wrote it: same heart, data, network and every option
/// that shapes the trajectory (batch, split, seed, Adam); only --epochs may grow. Each mismatch
/// names the field and the flag.
void require_resumable(const std::string& path, const VaeFile& checkpoint, const VaeFile& requested) {
  require_same_heart(path, checkpoint, requested.heart);
  auto mismatch = [&](const std::string& field, const std::string& found, const std::string& wanted,
                      const std::string& flag) {
    if (found == wanted) return;
    throw FileError(path + ": " + field + ": the checkpoint has " + found + ", this run asks for " + wanted + " (" +
                    flag + "); delete the checkpoint to start afresh");
  };
  const VaeArchitecture &a = checkpoint.state.architecture, &b = requested.state.architecture;
  mismatch("/architecture@hidden", std::to_string(a.hidden), std::to_string(b.hidden), "--hidden");
  mismatch("/architecture@latent", std::to_string(a.latent), std::to_string(b.latent), "--latent-dim");
  mismatch("/architecture@activation", to_string(a.activation), to_string(b.activation), "--activation");
  mismatch("/architecture@likelihood", to_string(a.likelihood), to_string(b.likelihood), "--likelihood");
  const TrainOptions &p = checkpoint.state.options, &q = requested.state.options;
  mismatch("/training@batch", std::to_string(p.batch), std::to_string(q.batch), "--batch");
  mismatch("/training@validation_fraction", fmt::format("{}", p.validation_fraction),
           fmt::format("{}", q.validation_fraction), "--validation");
  mismatch("/training@seed", std::to_string(p.seed), std::to_string(q.seed), "--seed");
  const AdamOptions &m = checkpoint.adam, &n = requested.adam;
  mismatch("/training@learning_rate", fmt::format("{} {} {} {}", m.learning_rate, m.beta1, m.beta2, m.epsilon),
           fmt::format("{} {} {} {}", n.learning_rate, n.beta1, n.beta2, n.epsilon), "Adam settings");
  mismatch("/meta@dataset_samples", std::to_string(checkpoint.data.samples), std::to_string(requested.data.samples),
           "the dataset or --max-samples");
  mismatch("/meta@dataset_checksum", fmt::format("{:016x}", checkpoint.data.checksum),
           fmt::format("{:016x}", requested.data.checksum), "the dataset's masks");
  if (checkpoint.state.epoch > q.epochs) {
    throw FileError(path + ": /training@epochs_completed: the checkpoint has " + std::to_string(checkpoint.state.epoch) +
                    " epochs, more than --epochs " + std::to_string(q.epochs));
  }
}

/// Mean Dice of the masks of @p rows and their reconstructions x̂(μ(x)), each thresholded at its
/// own Otsu threshold: the paper's evaluation (docs/vae.md), with truth = the mask itself.
VaeEvaluation held_out_dice(VaeEngine& engine, const MaskMatrix& masks, const std::vector<long>& rows) {
  VaeEvaluation evaluation;
  if (rows.empty()) return evaluation;
  const FloatMatrixRM decoded = engine.decode(engine.encode_loaded(rows).mean);
  const long n = masks.cols();
  std::vector<double> values(static_cast<size_t>(n));
  std::vector<bool> truth(static_cast<size_t>(n)), estimate(static_cast<size_t>(n));
  double sum = 0.0;
  for (long i = 0; i < decoded.rows(); ++i) {
    for (long k = 0; k < n; ++k) values[static_cast<size_t>(k)] = decoded(i, k);
    const double threshold = otsu_threshold(values);
    for (long k = 0; k < n; ++k) {
      truth[static_cast<size_t>(k)] = masks(rows[static_cast<size_t>(i)], k) != 0;
      estimate[static_cast<size_t>(k)] = values[static_cast<size_t>(k)] >= threshold;
    }
    const double dice = dice_coefficient(truth, estimate);
    evaluation.samples.push_back(rows[static_cast<size_t>(i)]);
    evaluation.dice.push_back(dice);
    sum += dice;
  }
  evaluation.mean_dice = sum / static_cast<double>(rows.size());
  return evaluation;
}

/// The priors (docs/latent-priors.md) from the encoder over the training split.
VaePriors fit_priors(VaeEngine& engine, const std::vector<long>& train_rows, std::uint64_t seed) {
  const VaeEncoding encoding = engine.encode_loaded(train_rows);
  const MatrixRM means = encoding.mean.cast<double>(), log_variances = encoding.log_variance.cast<double>();
  VaePriors priors;
  priors.isotropic = isotropic_prior(means.cols());
  priors.post1 = post1_prior(means, log_variances).mixture;
  priors.postk_seed = derive_seed(seed, kPostKSeedPurpose);
  PostKFit postk = postk_prior(means, log_variances, kPostKComponents, priors.postk_seed, kPostKMaxIterations);
  priors.postk = std::move(postk.mixture);
  priors.postk_objective = std::move(postk.objective);
  priors.postk_assignments.assign(postk.assignments.begin(), postk.assignments.end());
  priors.postk_iterations = postk.iterations;
  priors.postk_converged = postk.converged;
  return priors;
}

int run_train(const TrainCommandOptions& options, const Device& device) {
  validate(options);
  VaeArchitecture architecture;
  architecture.hidden = options.hidden;
  architecture.latent = options.latent;
  architecture.activation = parse_vae_activation(options.activation, "--activation");
  architecture.likelihood = parse_vae_likelihood(options.likelihood, "--likelihood");
  std::error_code ec;
  const std::string checkpoint = checkpoint_path(options.output);
  refuse_outputs_over_inputs({options.output, checkpoint}, {options.heart_file, options.dataset_file});
  // A bad output folder is found now, not after hours of training.
  { const AtomicOutput probe(options.output); }
  { const AtomicOutput probe(checkpoint); }
  if (std::filesystem::exists(checkpoint, ec) && !options.resume) {
    throw InputError(checkpoint + ": a checkpoint of an earlier run exists; pass --resume to continue it, or delete it "
                                  "to start afresh");
  }

  const Geometry geometry = read_geometry(options.heart_file);
  const HeartIdentity heart = heart_identity(geometry.heart);
  architecture.inputs = heart.nodes;
  architecture.validate();  // --hidden and --latent-dim against the heart, before the data set is read
  const InfarctDataset dataset = read_dataset(options.dataset_file, heart);
  const long samples = options.max_samples ? std::min(*options.max_samples, dataset.samples()) : dataset.samples();
  const MaskMatrix masks = dataset.mask_matrix().topRows(samples);

  VaeFile vae;
  vae.heart = heart;
  vae.heart_name = geometry.name;
  vae.heart_file = options.heart_file;
  vae.data = {options.dataset_file, samples, mask_checksum(masks)};
  TrainOptions train;
  train.epochs = options.epochs;
  train.batch = options.batch;
  train.validation_fraction = options.validation;
  train.seed = options.seed;
  vae.state = initial_vae_state(architecture, train);

  // --resume continues an interrupted run from its checkpoint, or a finished VAE (whose Adam state
  // makes it a checkpoint too) to a larger --epochs; with neither, it starts afresh, so that a
  // job script can always pass it.
  const std::string resume_from = !options.resume                           ? std::string()
                                  : std::filesystem::exists(checkpoint, ec)     ? checkpoint
                                  : std::filesystem::exists(options.output, ec) ? options.output
                                                                                : std::string();
  if (!resume_from.empty()) {
    VaeFile saved = read_vae_file(resume_from);
    if (resume_from == checkpoint && !saved.is_checkpoint()) {
      throw FileError(checkpoint + ": /meta@kind: a finished VAE, not a checkpoint");
    }
    require_resumable(resume_from, saved, vae);
    vae.state = std::move(saved.state);
    vae.state.options.epochs = options.epochs;
    spdlog::info("resuming {} after epoch {} of {}", resume_from, vae.state.epoch, options.epochs);
  } else if (options.resume) {
    spdlog::info("--resume: neither {} nor {} exists; starting from epoch 1", checkpoint, options.output);
  }

  auto engine = make_vae_engine(device, architecture, Precision::Float32, vae.adam);
  vae.trained_on = engine->description();
  engine->load_data(masks);
  const DataSplit split = split_data(samples, vae.state.options);
  spdlog::info("VAE {} → {} → {} → d = {} ({}, {}; {} parameters) on {}", architecture.inputs, architecture.hidden,
               architecture.hidden, architecture.latent, to_string(architecture.activation),
               to_string(architecture.likelihood), architecture.parameter_count(), vae.trained_on);
  spdlog::info("data: {} of {} samples of {} ({} train, {} held out); {} epochs, batch {}, seed {}", samples,
               dataset.samples(), options.dataset_file, split.train.size(), split.validation.size(), options.epochs,
               options.batch, options.seed);

  const long first_epoch = vae.state.epoch;
  const auto start = std::chrono::steady_clock::now();
  train_vae(*engine, vae.state, [&](const VaeState& state) {
    // AtomicOutput renames the new checkpoint over the old only once it is complete, so a kill at
    // any moment leaves the previous good one.
    VaeFile snapshot = vae;
    snapshot.state = state;
    write_vae_file(checkpoint, snapshot);
  });
  const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const long trained = (vae.state.epoch - first_epoch) * static_cast<long>(split.train.size());
  if (trained > 0) {
    spdlog::info("trained {} epoch(s) in {:.1f} s ({:.4g} samples/s)", vae.state.epoch - first_epoch, train_s,
                 static_cast<double>(trained) / train_s);
  }

  vae.priors = fit_priors(*engine, split.train, options.seed);
  const VaePriors& priors = *vae.priors;
  spdlog::info("latent priors from {} training codes: Post-1 mean ({:.4g}), Post-K: {} components, mean KL {:.4g} → "
               "{:.4g} in {} iteration(s){}",
               split.train.size(), fmt::join(priors.post1.means.front().data(),
                                              priors.post1.means.front().data() + architecture.latent, ", "),
               priors.postk.components(), priors.postk_objective.front(), priors.postk_objective.back(),
               priors.postk_iterations, priors.postk_converged ? "" : " (not converged)");
  vae.evaluation = held_out_dice(*engine, masks, split.validation);
  if (vae.evaluation->samples.empty()) {
    spdlog::info("no held-out split (--validation 0): no reconstruction Dice");
  } else {
    spdlog::info("held-out reconstruction: mean Dice {:.4f} over {} samples (decoded encoder mean ≥ Otsu threshold)",
                 vae.evaluation->mean_dice, vae.evaluation->samples.size());
  }
  write_vae_file(options.output, vae);
  std::filesystem::remove(checkpoint, ec);
  spdlog::info("wrote {}", options.output);
  return 0;
}

}  // namespace

Runner register_train(CLI::App& app) {
  auto options = std::make_shared<TrainCommandOptions>();
  CLI::App* command = app.add_subcommand("train", "Train the VAE on a dataset of infarct masks; fit the latent priors");
  command->add_option("heart", options->heart_file, "Heart file (`cardiobo geometry`)")->required();
  command->add_option("dataset", options->dataset_file, "Dataset file (`cardiobo dataset`) of this heart")->required();
  command->add_option("-o,--output", options->output, "VAE file to write (HDF5), e.g. vae.h5")->required();
  command->add_option("--latent-dim", options->latent, "Latent dimension d")->capture_default_str();
  command->add_option("--epochs", options->epochs, "Epochs in all (with --resume: including those done)")
      ->capture_default_str();
  command->add_option("--batch", options->batch, "Samples per Adam step")->capture_default_str();
  command->add_option("--hidden", options->hidden, "Units in each of the two hidden layers per side")
      ->capture_default_str();
  command->add_option("--activation", options->activation, "Hidden activation: sigmoid (paper), elu or softplus")
      ->capture_default_str();
  command->add_option("--likelihood", options->likelihood, "bernoulli (paper) or gaussian (squared error)")
      ->capture_default_str();
  command->add_option("--validation", options->validation, "Fraction of samples held out, in [0, 1)")
      ->capture_default_str();
  command->add_option("--seed", options->seed, "Seed of initialisation, split, shuffles, noise and Post-K")
      ->capture_default_str()
      ->check(seed_range());
  command->add_flag("--resume", options->resume,
                    "Continue from OUTPUT.checkpoint.h5 (written after every epoch), else train OUTPUT further, else start afresh");
  add_device_option(*command, options->device);
  command->add_option("--max-samples", options->max_samples, "Train on the first N samples only (quick runs)");
  command->footer(
      "After every epoch the state is written to OUTPUT.checkpoint.h5 (atomically); a run killed at any\n"
      "point continues with --resume and reaches the weights of an uninterrupted run bit for bit. At the end\n"
      "the priors (isotropic, Post-1, Post-K with K = 10) and the held-out Dice go into OUTPUT and the\n"
      "checkpoint is removed (docs/vae.md, \"Training from the command line\").");
  return [options](const Device& device) { return run_train(*options, device); };
}

}  // namespace cardiobo::app
