// The VAE file (cardiobo.vae) and the codes file (cardiobo.codes), docs/file-formats.md.

#include "cardiobo/io/vae_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>

#include "cardiobo/support/error.hpp"
#include "cardiobo/support/hash.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "io/yaml_number.hpp"

namespace cardiobo {

namespace {

constexpr const char* kPriorNames[3] = {"isotropic", "post1", "postk"};

/// Random-looking float32 weights and moments barely deflate, and a checkpoint is rewritten every
/// epoch: store them uncompressed.
const h5::StorageOptions kUncompressed{false, 0};

std::string config_yaml(const VaeFile& vae) {
  const VaeState& s = vae.state;
  YAML::Node train;
  train["heart"] = vae.heart_file;
  train["dataset"] = vae.data.path;
  train["samples"] = vae.data.samples;
  train["latent_dim"] = s.architecture.latent;
  train["hidden"] = s.architecture.hidden;
  train["activation"] = to_string(s.architecture.activation);
  train["likelihood"] = to_string(s.architecture.likelihood);
  train["epochs"] = s.options.epochs;
  train["batch"] = s.options.batch;
  train["validation"] = yaml_number(s.options.validation_fraction);
  train["seed"] = s.options.seed;
  train["learning_rate"] = yaml_number(vae.adam.learning_rate);
  YAML::Node root;
  root["train"] = train;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

void write_mixture(h5::File& file, const std::string& group, const GaussianMixture& mixture) {
  const GaussianMixtureArrays arrays = flatten_mixture(mixture);
  const auto k = static_cast<std::uint64_t>(arrays.components), d = static_cast<std::uint64_t>(arrays.dimension);
  file.write(group + "/weights", arrays.weights);
  file.write(group + "/means", arrays.means.data(), {k, d});
  file.write(group + "/covariances", arrays.covariances.data(), {k, d, d});
  file.set_attribute(group, "components", static_cast<std::int64_t>(k));
}

std::string shape_text(const std::vector<std::uint64_t>& dims) {
  std::string text;
  for (size_t i = 0; i < dims.size(); ++i) text += (i ? "×" : "") + std::to_string(dims[i]);
  return text.empty() ? "scalar" : text;
}

/// Reads back what write_mixture wrote, checking the shapes against d and that the mixture is a
/// valid density (weights summing to 1, positive-definite covariances).
GaussianMixture read_mixture(const h5::File& file, const std::string& group, long dimension) {
  const std::string& path = file.name();
  GaussianMixtureArrays arrays;
  arrays.dimension = dimension;
  arrays.weights = file.read_vector<double>(group + "/weights", -1);
  arrays.components = static_cast<long>(arrays.weights.size());
  if (arrays.components < 1) throw FileError(path + ": " + group + "/weights: no components");
  const auto k = static_cast<std::uint64_t>(arrays.components), d = static_cast<std::uint64_t>(dimension);
  std::vector<std::uint64_t> dims;
  arrays.means = file.read<double>(group + "/means", &dims);
  if (dims != std::vector<std::uint64_t>{k, d}) {
    throw FileError(path + ": " + group + "/means: shape " + shape_text(dims) + ", expected " +
                    shape_text({k, d}) + " (components × latent dimension)");
  }
  arrays.covariances = file.read<double>(group + "/covariances", &dims);
  if (dims != std::vector<std::uint64_t>{k, d, d}) {
    throw FileError(path + ": " + group + "/covariances: shape " + shape_text(dims) + ", expected " +
                    shape_text({k, d, d}));
  }
  GaussianMixture mixture = unflatten_mixture(arrays);
  try {
    const GaussianMixtureDensity check(mixture);
  } catch (const InputError& e) {
    throw FileError(path + ": " + group + ": not a valid Gaussian mixture (" + e.what() + ")");
  }
  return mixture;
}

/// A float vector of @p length finite values (parameters, Adam moments).
std::vector<float> read_finite(const h5::File& file, const std::string& dataset, long length) {
  std::vector<float> values = file.read_vector<float>(dataset, length);
  for (size_t k = 0; k < values.size(); ++k) {
    if (!std::isfinite(values[k])) {
      throw FileError(file.name() + ": " + dataset + ": entry " + std::to_string(k) + " is not finite");
    }
  }
  return values;
}

long positive_attribute(const h5::File& file, const std::string& object, const std::string& name) {
  const std::int64_t value = file.attribute_int(object, name);
  if (value < 1) {
    throw FileError(file.name() + ": " + object + "@" + name + ": " + std::to_string(value) + ", expected ≥ 1");
  }
  return static_cast<long>(value);
}

std::uint64_t read_hex64(const h5::File& file, const std::string& object, const std::string& name) {
  const std::string text = file.attribute_string(object, name);
  const bool well_formed = text.size() == 18 && text.compare(0, 2, "0x") == 0 &&
                           text.find_first_not_of("0123456789abcdef", 2) == std::string::npos;
  if (!well_formed) {
    throw FileError(file.name() + ": " + object + "@" + name + ": '" + text + "', expected 0x and 16 hex digits");
  }
  return std::stoull(text.substr(2), nullptr, 16);
}

}  // namespace

const std::vector<std::string>& vae_layer_names() {
  static const std::vector<std::string> names = {"encoder_1", "encoder_2", "encoder_head",
                                                 "decoder_1", "decoder_2", "decoder_output"};
  return names;
}

std::uint64_t mask_checksum(const MaskMatrix& masks) {
  // Row-major: sample after sample, so a reordered sample changes the hash.
  return fnv1a64(masks.data(), static_cast<std::size_t>(masks.size()));
}

void write_vae_file(const std::string& path, const VaeFile& vae) {
  const VaeState& state = vae.state;
  const VaeArchitecture& arch = state.architecture;
  const auto count = static_cast<size_t>(arch.parameter_count());
  if (state.parameters.size() != count || state.adam.first_moment.size() != count ||
      state.adam.second_moment.size() != count) {
    throw InputError(path + ": parameters and Adam moments must have " + std::to_string(count) +
                     " entries for this architecture");
  }
  if (static_cast<long>(state.curve.size()) != state.epoch) {
    throw InputError(path + ": the training curve has " + std::to_string(state.curve.size()) + " epochs, the state " +
                     std::to_string(state.epoch));
  }
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kVaeSchema, kVaeSchemaVersion, config_yaml(vae), state.options.seed);
    file.set_attribute("/meta", "kind", std::string(vae.is_checkpoint() ? "checkpoint" : "vae"));
    file.set_attribute("/meta", "heart", vae.heart_name);
    file.set_attribute("/meta", "heart_file", vae.heart_file);
    write_heart_identity(file, vae.heart);
    file.set_attribute("/meta", "dataset_file", vae.data.path);
    file.set_attribute("/meta", "dataset_samples", static_cast<std::int64_t>(vae.data.samples));
    file.set_attribute("/meta", "dataset_checksum", hash_text(vae.data.checksum));
    file.set_attribute("/meta", "trained_on", vae.trained_on);

    file.create_group("/architecture");
    file.set_attribute("/architecture", "inputs", static_cast<std::int64_t>(arch.inputs));
    file.set_attribute("/architecture", "hidden", static_cast<std::int64_t>(arch.hidden));
    file.set_attribute("/architecture", "latent", static_cast<std::int64_t>(arch.latent));
    file.set_attribute("/architecture", "activation", to_string(arch.activation));
    file.set_attribute("/architecture", "likelihood", to_string(arch.likelihood));
    file.create_group("/normalisation");
    file.set_attribute("/normalisation", "theta_healthy", state.normalisation.theta_healthy);
    file.set_attribute("/normalisation", "theta_infarct", state.normalisation.theta_infarct);
    file.set_attribute("/normalisation", "formula", std::string("x = (theta - theta_healthy) / (theta_infarct - theta_healthy)"));

    file.write("/parameters", state.parameters, kUncompressed);
    file.set_attribute("/parameters", "layout",
                       std::string("float32, layers in /layers order; layer l: W (inputs x outputs, row-major) at "
                                   "weight_offset, then b (outputs) at bias_offset; y = act(x W + b)"));
    const std::vector<VaeLayer> layers = vae_layers(arch);
    for (size_t l = 0; l < layers.size(); ++l) {
      const std::string group = "/layers/" + vae_layer_names()[l];
      file.create_group(group);
      file.set_attribute(group, "index", static_cast<std::int64_t>(l));
      file.set_attribute(group, "inputs", static_cast<std::int64_t>(layers[l].inputs));
      file.set_attribute(group, "outputs", static_cast<std::int64_t>(layers[l].outputs));
      file.set_attribute(group, "weight_offset", static_cast<std::int64_t>(layers[l].weight_offset));
      file.set_attribute(group, "bias_offset", static_cast<std::int64_t>(layers[l].bias_offset));
      // The encoder head (μ, log σ²) and the output layer (logits or mean) are linear.
      const bool activated = l != 2 && l != 5;
      file.set_attribute(group, "activation", activated ? to_string(arch.activation) : std::string("none"));
    }

    file.create_group("/training");
    file.set_attribute("/training", "epochs", static_cast<std::int64_t>(state.options.epochs));
    file.set_attribute("/training", "epochs_completed", static_cast<std::int64_t>(state.epoch));
    file.set_attribute("/training", "batch", static_cast<std::int64_t>(state.options.batch));
    file.set_attribute("/training", "validation_fraction", state.options.validation_fraction);
    // Bit-preserving: seeds ≥ 2⁶³ read back through the same cast.
    file.set_attribute("/training", "seed", static_cast<std::int64_t>(state.options.seed));
    file.set_attribute("/training", "data_samples", static_cast<std::int64_t>(state.data_samples));
    file.set_attribute("/training", "learning_rate", vae.adam.learning_rate);
    file.set_attribute("/training", "beta1", vae.adam.beta1);
    file.set_attribute("/training", "beta2", vae.adam.beta2);
    file.set_attribute("/training", "epsilon", vae.adam.epsilon);
    std::vector<std::int64_t> epoch;
    std::vector<double> columns[7];
    for (const EpochRecord& r : state.curve) {
      epoch.push_back(r.epoch);
      const double values[7] = {r.train.reconstruction, r.train.kl, r.train.total(), r.validation.reconstruction,
                                r.validation.kl, r.validation.total(), r.seconds};
      for (int c = 0; c < 7; ++c) columns[c].push_back(values[c]);
    }
    file.write("/training/curve/epoch", epoch);
    const char* names[7] = {"train_reconstruction", "train_kl", "train_total", "validation_reconstruction",
                            "validation_kl", "validation_total", "seconds"};
    for (int c = 0; c < 7; ++c) file.write(std::string("/training/curve/") + names[c], columns[c]);
    file.set_attribute("/training/curve", "units", std::string("nats per sample (mean); seconds per epoch"));

    file.create_group("/adam");
    file.set_attribute("/adam", "step", static_cast<std::int64_t>(state.adam.step));
    file.write("/adam/first_moment", state.adam.first_moment, kUncompressed);
    file.write("/adam/second_moment", state.adam.second_moment, kUncompressed);

    if (vae.priors) {
      const VaePriors& p = *vae.priors;
      const GaussianMixture* mixtures[3] = {&p.isotropic, &p.post1, &p.postk};
      for (int k = 0; k < 3; ++k) write_mixture(file, std::string("/priors/") + kPriorNames[k], *mixtures[k]);
      file.write("/priors/postk/objective", p.postk_objective);
      file.write("/priors/postk/assignments", p.postk_assignments);
      file.set_attribute("/priors/postk", "iterations", static_cast<std::int64_t>(p.postk_iterations));
      file.set_attribute("/priors/postk", "converged", static_cast<std::int64_t>(p.postk_converged ? 1 : 0));
      file.set_attribute("/priors/postk", "seed", static_cast<std::int64_t>(p.postk_seed));
    }
    if (vae.evaluation && !vae.evaluation->samples.empty()) {
      file.write("/evaluation/samples", vae.evaluation->samples);
      file.write("/evaluation/dice", vae.evaluation->dice);
      file.set_attribute("/evaluation", "mean_dice", vae.evaluation->mean_dice);
      file.set_attribute("/evaluation", "method",
                         std::string("held-out split; Dice of the mask and decode(encoder mean) >= its Otsu threshold"));
    }
    file.close();
  }
  output.commit();
}

VaeFile read_vae_file(const std::string& path) {
  const h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kVaeSchema, kVaeSchemaVersion);
  auto fail = [&](const std::string& field, const std::string& problem) -> void {
    throw FileError(path + ": " + field + ": " + problem);
  };
  VaeFile vae;
  vae.heart = read_heart_identity(file);
  vae.heart_name = file.attribute_string("/meta", "heart");
  const std::string kind = file.attribute_string("/meta", "kind");
  if (kind != "vae" && kind != "checkpoint") fail("/meta@kind", "'" + kind + "', expected vae or checkpoint");
  vae.data.path = file.attribute_string("/meta", "dataset_file");
  vae.data.samples = positive_attribute(file, "/meta", "dataset_samples");
  vae.data.checksum = read_hex64(file, "/meta", "dataset_checksum");
  vae.trained_on = file.attribute_string("/meta", "trained_on");
  vae.heart_file = file.attribute_string("/meta", "heart_file");

  VaeState& state = vae.state;
  VaeArchitecture& arch = state.architecture;
  arch.inputs = positive_attribute(file, "/architecture", "inputs");
  arch.hidden = positive_attribute(file, "/architecture", "hidden");
  arch.latent = positive_attribute(file, "/architecture", "latent");
  try {
    arch.activation = parse_vae_activation(file.attribute_string("/architecture", "activation"), "activation");
    arch.likelihood = parse_vae_likelihood(file.attribute_string("/architecture", "likelihood"), "likelihood");
  } catch (const ConfigError& e) {
    fail("/architecture", e.what());
  }
  try {
    arch.validate();
  } catch (const InputError& e) {
    fail("/architecture", e.what());
  }
  if (arch.inputs != vae.heart.nodes) {
    fail("/architecture@inputs", std::to_string(arch.inputs) + ", but the heart has " + std::to_string(vae.heart.nodes) +
                                     " nodes");
  }
  state.normalisation.theta_healthy = file.attribute_double("/normalisation", "theta_healthy");
  state.normalisation.theta_infarct = file.attribute_double("/normalisation", "theta_infarct");
  if (!(std::isfinite(state.normalisation.theta_healthy) && std::isfinite(state.normalisation.theta_infarct) &&
        state.normalisation.theta_infarct != state.normalisation.theta_healthy)) {
    fail("/normalisation", "theta_healthy and theta_infarct must be finite and different");
  }

  const long count = arch.parameter_count();
  state.parameters = read_finite(file, "/parameters", count);
  const std::vector<VaeLayer> layers = vae_layers(arch);
  for (size_t l = 0; l < layers.size(); ++l) {
    // Readers in other languages slice /parameters by these: they must say what the code does.
    const std::string group = "/layers/" + vae_layer_names()[l];
    const long found[4] = {static_cast<long>(file.attribute_int(group, "inputs")),
                           static_cast<long>(file.attribute_int(group, "outputs")),
                           static_cast<long>(file.attribute_int(group, "weight_offset")),
                           static_cast<long>(file.attribute_int(group, "bias_offset"))};
    const long expected[4] = {layers[l].inputs, layers[l].outputs, layers[l].weight_offset, layers[l].bias_offset};
    for (int k = 0; k < 4; ++k) {
      if (found[k] != expected[k]) fail(group, "shape/offsets disagree with /architecture");
    }
  }

  TrainOptions& options = state.options;
  options.epochs = positive_attribute(file, "/training", "epochs");
  options.batch = positive_attribute(file, "/training", "batch");
  options.validation_fraction = file.attribute_double("/training", "validation_fraction");
  if (!(options.validation_fraction >= 0.0 && options.validation_fraction < 1.0)) {
    fail("/training@validation_fraction", "expected a value in [0, 1)");
  }
  options.seed = static_cast<std::uint64_t>(file.attribute_int("/training", "seed"));
  state.data_samples = static_cast<long>(file.attribute_int("/training", "data_samples"));
  if (state.data_samples != vae.data.samples) {
    fail("/training@data_samples", std::to_string(state.data_samples) + ", but /meta@dataset_samples is " +
                                       std::to_string(vae.data.samples));
  }
  vae.adam.learning_rate = file.attribute_double("/training", "learning_rate");
  vae.adam.beta1 = file.attribute_double("/training", "beta1");
  vae.adam.beta2 = file.attribute_double("/training", "beta2");
  vae.adam.epsilon = file.attribute_double("/training", "epsilon");
  state.epoch = positive_attribute(file, "/training", "epochs_completed");
  if (state.epoch > options.epochs) {
    fail("/training@epochs_completed", std::to_string(state.epoch) + " is more than @epochs " + std::to_string(options.epochs));
  }
  const std::vector<std::int64_t> epochs = file.read_vector<std::int64_t>("/training/curve/epoch", state.epoch);
  const char* names[7] = {"train_reconstruction", "train_kl", "train_total", "validation_reconstruction",
                          "validation_kl", "validation_total", "seconds"};
  std::vector<double> columns[7];
  for (int c = 0; c < 7; ++c) columns[c] = file.read_vector<double>(std::string("/training/curve/") + names[c], state.epoch);
  const long train_rows = state.data_samples - std::lround(options.validation_fraction * state.data_samples);
  const long validation_rows = state.data_samples - train_rows;
  for (long e = 0; e < state.epoch; ++e) {
    if (epochs[static_cast<size_t>(e)] != e + 1) fail("/training/curve/epoch", "expected 1, 2, …, " + std::to_string(state.epoch));
    EpochRecord r;
    r.epoch = e + 1;
    r.train = {columns[0][static_cast<size_t>(e)], columns[1][static_cast<size_t>(e)], train_rows};
    r.validation = {columns[3][static_cast<size_t>(e)], columns[4][static_cast<size_t>(e)], validation_rows};
    r.seconds = columns[6][static_cast<size_t>(e)];
    state.curve.push_back(r);
  }

  state.adam.step = static_cast<long>(file.attribute_int("/adam", "step"));
  if (state.adam.step < 0) fail("/adam@step", "negative");
  state.adam.first_moment = read_finite(file, "/adam/first_moment", count);
  state.adam.second_moment = read_finite(file, "/adam/second_moment", count);
  for (size_t k = 0; k < state.adam.second_moment.size(); ++k) {
    if (state.adam.second_moment[k] < 0.0f) fail("/adam/second_moment", "entry " + std::to_string(k) + " is negative");
  }

  if (kind == "vae") {
    VaePriors priors;
    GaussianMixture* mixtures[3] = {&priors.isotropic, &priors.post1, &priors.postk};
    for (int k = 0; k < 3; ++k) *mixtures[k] = read_mixture(file, std::string("/priors/") + kPriorNames[k], arch.latent);
    priors.postk_objective = file.read_vector<double>("/priors/postk/objective", -1);
    priors.postk_assignments = file.read_vector<std::int32_t>("/priors/postk/assignments", -1);
    for (std::int32_t a : priors.postk_assignments) {
      if (a < 0 || a >= priors.postk.components()) fail("/priors/postk/assignments", "cluster " + std::to_string(a) + " out of range");
    }
    priors.postk_iterations = static_cast<long>(file.attribute_int("/priors/postk", "iterations"));
    priors.postk_converged = file.attribute_int("/priors/postk", "converged") != 0;
    priors.postk_seed = static_cast<std::uint64_t>(file.attribute_int("/priors/postk", "seed"));
    vae.priors = std::move(priors);
    if (file.exists("/evaluation")) {
      VaeEvaluation evaluation;
      evaluation.samples = file.read_vector<std::int64_t>("/evaluation/samples", -1);
      evaluation.dice = file.read_vector<double>("/evaluation/dice", static_cast<long>(evaluation.samples.size()));
      evaluation.mean_dice = file.attribute_double("/evaluation", "mean_dice");
      vae.evaluation = std::move(evaluation);
    }
  }
  return vae;
}

void require_same_heart(const std::string& path, const VaeFile& vae, const HeartIdentity& heart) {
  if (vae.heart == heart) return;
  const h5::File file = h5::File::open_read(path);
  require_same_heart(file, vae.heart, heart);
}

void write_codes_file(const std::string& path, const LatentCodes& codes) {
  const long samples = codes.mean.rows();
  const bool has_metadata = !codes.size_fraction.empty();
  if (codes.log_variance.rows() != samples || codes.log_variance.cols() != codes.mean.cols()) {
    throw InputError(path + ": μ and log σ² differ in shape");
  }
  if (has_metadata &&
      (static_cast<long>(codes.size_fraction.size()) != samples || static_cast<long>(codes.dominant_segment.size()) != samples ||
       static_cast<long>(codes.family.size()) != samples || static_cast<long>(codes.seed_node.size()) != samples ||
       codes.centre_mm.rows() != samples)) {
    throw InputError(path + ": the sample metadata must have one entry per code");
  }
  YAML::Node encode;
  encode["vae"] = codes.vae_path;
  encode["input"] = codes.source_path;
  YAML::Node root;
  root["encode"] = encode;
  YAML::Emitter out;
  out << root;
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kCodesSchema, kCodesSchemaVersion, std::string(out.c_str()) + "\n", 0);
    write_heart_identity(file, codes.heart);
    file.set_attribute("/meta", "vae_file", codes.vae_path);
    file.set_attribute("/meta", "source_file", codes.source_path);
    file.set_attribute("/meta", "source_schema", codes.source_schema);
    file.write_matrix("/codes/mean", codes.mean);
    file.write_matrix("/codes/log_variance", codes.log_variance);
    file.set_attribute("/codes", "layout", std::string("samples x d, float32: q(z|x) = N(mean, diag exp(log_variance))"));
    if (has_metadata) {
      file.write("/samples/size_fraction", codes.size_fraction);
      file.write("/samples/seed_node", codes.seed_node);
      file.write_matrix("/samples/centre_mm", codes.centre_mm);
      file.write("/samples/dominant_segment", codes.dominant_segment);
      file.write("/samples/family", codes.family);
    }
    file.close();
  }
  output.commit();
}

}  // namespace cardiobo
