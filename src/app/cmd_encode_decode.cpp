// cardiobo encode: q(z | x) = N(μ, diag σ²) of every sample of a dataset (or every field of a θ
// file) under a trained VAE, into a codes file for latent-space plots (the paper's Fig. 5).
// cardiobo decode: the decoder mean θ(z) of given latent points, into a θ file for `simulate`.

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "app/app.hpp"
#include "cardiobo/forward/backend.hpp"
#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/io/vae_file.hpp"

namespace cardiobo::app {

namespace {

/// Rows encoded per pass: bounds the float copy of the input (4096 × N floats, ~25 MB at N = 1500).
constexpr long kEncodeRows = 4096;

struct EncodeCommandOptions {
  std::string vae_file, dataset_file, theta_file, output;
  std::string device = "auto";
};

struct DecodeCommandOptions {
  std::string heart_file, vae_file, output;
  std::vector<std::string> points;  ///< --z, one "z1,z2,..." per field
  std::string points_file;          ///< --z-file, one point per line after the --z ones
  std::string device = "auto";
};

/// "0.3,-1.2" (or "0.3 -1.2") as d numbers; InputError naming @p source (the flag, or file:line).
std::vector<double> parse_point(const std::string& text, long dimension, const std::string& source) {
  std::vector<double> z;
  std::string separated = text;
  for (char& c : separated) {
    if (c == ',' || c == '\t') c = ' ';
  }
  std::istringstream items(separated);
  std::string item;
  while (items >> item) {
    size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(item, &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(value)) {
      throw InputError(source + ": '" + item + "' is not a finite number");
    }
    z.push_back(value);
  }
  if (static_cast<long>(z.size()) != dimension) {
    throw InputError(source + ": " + std::to_string(z.size()) + " value(s), the VAE's latent space has " +
                     std::to_string(dimension) + " dimensions");
  }
  return z;
}

/// The latent points of --z, then those of --z-file (one per line; blank lines and '#' comments
/// skipped), each with the text recorded in the output's provenance.
std::vector<std::pair<std::vector<double>, std::string>> read_points(const DecodeCommandOptions& options, long dimension) {
  std::vector<std::pair<std::vector<double>, std::string>> points;
  for (const std::string& text : options.points) points.emplace_back(parse_point(text, dimension, "--z \"" + text + "\""), text);
  if (options.points_file.empty()) return points;
  std::ifstream file(options.points_file);
  if (!file) throw InputError(options.points_file + ": cannot be read (--z-file)");
  std::string line;
  for (long number = 1; std::getline(file, line); ++number) {
    line = line.substr(0, line.find('#'));
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> z = parse_point(line, dimension, options.points_file + ":" + std::to_string(number));
    points.emplace_back(z, fmt::format("{}", fmt::join(z, ",")));  // shortest round-trip digits
  }
  if (file.bad()) throw InputError(options.points_file + ": read error (--z-file)");
  return points;
}

/// The engine of the VAE read from a file, with its trained parameters.
std::unique_ptr<VaeEngine> trained_engine(const VaeFile& vae, const Device& device) {
  auto engine = make_vae_engine(device, vae.state.architecture, Precision::Float32, vae.adam);
  engine->set_parameters(vae.state.parameters);
  return engine;
}

int run_encode(const EncodeCommandOptions& options, const Device& device) {
  if (options.dataset_file.empty() == options.theta_file.empty()) {
    throw InputError("encode: give either a dataset file or --theta FILE");
  }
  const std::string& input = options.dataset_file.empty() ? options.theta_file : options.dataset_file;
  refuse_outputs_over_inputs({options.output}, {options.vae_file, input});
  { const AtomicOutput probe(options.output); }
  const VaeFile vae = read_vae_file(options.vae_file);
  const VaeNormalisation& normalisation = vae.state.normalisation;
  auto engine = trained_engine(vae, device);

  LatentCodes codes;
  codes.heart = vae.heart;
  codes.vae_path = options.vae_file;
  codes.source_path = input;
  const long nodes = vae.heart.nodes, d = vae.state.architecture.latent;
  if (!options.dataset_file.empty()) {
    // read_dataset refuses a dataset of another heart than the VAE's.
    const InfarctDataset dataset = read_dataset(options.dataset_file, vae.heart);
    codes.source_schema = kDatasetSchema;
    codes.size_fraction = dataset.size_fraction;
    codes.dominant_segment = dataset.dominant_segment;
    codes.family = dataset.family;
    codes.seed_node = dataset.seed_node;
    codes.centre_mm = dataset.centre_mm;
    // A mask stands for θ ∈ {healthy, infarct} (docs/dataset.md); with the default normalisation
    // these are exactly x = 0 and 1, the values the VAE was trained on.
    const float x_of[2] = {static_cast<float>(normalisation.to_x(kHealthyTheta)),
                           static_cast<float>(normalisation.to_x(kInfarctTheta))};
    const auto masks = dataset.mask_matrix();
    codes.mean.resize(dataset.samples(), d);
    codes.log_variance.resize(dataset.samples(), d);
    FloatMatrixRM x;
    for (long first = 0; first < dataset.samples(); first += kEncodeRows) {
      const long rows = std::min(kEncodeRows, dataset.samples() - first);
      x.resize(rows, nodes);
      for (long r = 0; r < rows; ++r) {
        for (long i = 0; i < nodes; ++i) x(r, i) = x_of[masks(first + r, i) != 0];
      }
      const VaeEncoding part = engine->encode(x);
      codes.mean.middleRows(first, rows) = part.mean;
      codes.log_variance.middleRows(first, rows) = part.log_variance;
    }
  } else {
    const MatrixRM theta = read_theta(options.theta_file, vae.heart);
    validate_theta(theta, nodes, options.theta_file);
    codes.source_schema = h5::read_meta(h5::File::open_read(options.theta_file)).schema;
    const VaeEncoding encoding = engine->encode(normalisation.to_x(MatrixRM(theta.transpose())));
    codes.mean = encoding.mean;
    codes.log_variance = encoding.log_variance;
  }
  write_codes_file(options.output, codes);
  spdlog::info("encoded {} sample(s) of {} into d = {} codes on {}; wrote {}", codes.mean.rows(), input, d,
               engine->description(), options.output);
  return 0;
}

int run_decode(const DecodeCommandOptions& options, const Device& device) {
  if (options.points.empty() && options.points_file.empty()) {
    throw InputError("decode: give at least one --z point, e.g. --z \"0.3,-1.2\", or a --z-file");
  }
  refuse_outputs_over_inputs({options.output}, {options.heart_file, options.vae_file, options.points_file});
  { const AtomicOutput probe(options.output); }
  const Geometry geometry = read_geometry(options.heart_file);
  const VaeFile vae = read_vae_file(options.vae_file);
  require_same_heart(options.vae_file, vae, heart_identity(geometry.heart));
  const long d = vae.state.architecture.latent;
  const auto points = read_points(options, d);
  if (points.empty()) throw InputError(options.points_file + ": no latent point in the file (--z-file)");
  const long fields = static_cast<long>(points.size());
  FloatMatrixRM z(fields, d);
  std::string points_yaml;
  for (long b = 0; b < fields; ++b) {
    const auto& [point, text] = points[static_cast<size_t>(b)];
    for (long j = 0; j < d; ++j) z(b, j) = static_cast<float>(point[static_cast<size_t>(j)]);
    points_yaml += "    - [" + text + "]\n";
  }
  auto engine = trained_engine(vae, device);
  // θ = 0.15 + 0.35 x̂: the decoder mean mapped back (docs/estimate.md: θ(z) = decoder mean).
  const MatrixRM theta = vae.state.normalisation.to_theta(engine->decode(z));
  const std::string config = "decode:\n  heart: " + options.heart_file + "\n  vae: " + options.vae_file + "\n  z:\n" +
                             points_yaml;
  write_theta(options.output, MatrixRM(theta.transpose()), config, vae.state.options.seed);
  spdlog::info("decoded {} latent point(s) into θ fields of {} nodes on {}; wrote {}", fields, geometry.heart.size(),
               engine->description(), options.output);
  return 0;
}

}  // namespace

Runner register_encode(CLI::App& app) {
  auto options = std::make_shared<EncodeCommandOptions>();
  CLI::App* command =
      app.add_subcommand("encode", "Encode a dataset's masks (or θ fields) with a trained VAE: μ and log σ² per sample");
  command->add_option("vae", options->vae_file, "VAE file (`cardiobo train`)")->required();
  command->add_option("dataset", options->dataset_file, "Dataset file (`cardiobo dataset`) of the VAE's heart");
  command->add_option("--theta", options->theta_file, "θ fields instead of a dataset: a θ, estimate, simulation or synthesised-ECG file (see simulate --theta)");
  command->add_option("-o,--output", options->output, "Codes file to write (HDF5), e.g. codes.h5")->required();
  add_device_option(*command, options->device);
  command->footer("The codes file holds /codes/mean and /codes/log_variance (samples × d) and, for a dataset, its\n"
                  "per-sample metadata (/samples/...); tools/plot_latent.py draws them (docs/file-formats.md).");
  return [options](const Device& device) { return run_encode(*options, device); };
}

}  // namespace cardiobo::app

namespace cardiobo::app {

Runner register_decode(CLI::App& app) {
  auto options = std::make_shared<DecodeCommandOptions>();
  CLI::App* command =
      app.add_subcommand("decode", "Decode latent points with a trained VAE into θ fields (a θ file for simulate)");
  command->add_option("heart", options->heart_file, "Heart file the VAE was trained for")->required();
  command->add_option("vae", options->vae_file, "VAE file (`cardiobo train`)")->required();
  command->add_option("--z", options->points, "Latent point \"z1,z2,...\" (d values); repeat for more fields")
      ->take_all();
  command->add_option("--z-file", options->points_file,
                      "Text file of latent points, one per line (values separated by commas or spaces; '#' comments), "
                      "decoded after the --z ones");
  command->add_option("-o,--output", options->output, "θ file to write (HDF5), e.g. theta.h5")->required();
  add_device_option(*command, options->device);
  return [options](const Device& device) { return run_decode(*options, device); };
}

}  // namespace cardiobo::app
