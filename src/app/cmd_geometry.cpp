// cardiobo geometry: build (or import) a patient's heart–torso geometry into a heart file.

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <optional>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/geometry_config.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/geometry_imports.hpp"

namespace cardiobo::app {

namespace {

struct GeometryOptions {
  CommonOptions common;
  std::string output;
  std::optional<long long> nodes;
  std::optional<double> spacing_mm;
  std::optional<long long> seed;
  std::optional<std::string> name;
};

int run_geometry(const GeometryOptions& options) {
  if (options.nodes && options.spacing_mm) throw ConfigError("command line: --nodes and --spacing exclude each other");
  std::vector<ConfigOverride> overrides = overrides_of(options.common);
  // Dedicated flags come last, so they win over --set; a node count and a spacing exclude each other.
  if (options.nodes) {
    overrides.push_back({"heart.spacing_mm", "~"});
    overrides.push_back({"heart.nodes", std::to_string(*options.nodes)});
  }
  if (options.spacing_mm) {
    overrides.push_back({"heart.nodes", "~"});
    overrides.push_back({"heart.spacing_mm", std::to_string(*options.spacing_mm)});
  }
  if (options.seed) overrides.push_back({"seed", std::to_string(*options.seed)});
  if (options.name) {
    YAML::Emitter quoted;  // a YAML scalar that reads back as exactly this text, quotes and all
    quoted << YAML::DoubleQuoted << *options.name;
    overrides.push_back({"name", quoted.c_str()});
  }
  const GeometryConfig config =
      read_geometry_config(load_config(options.common, overrides), config_folder(options.common));

  // One heart file per run: rank 0 builds and writes it; other ranks of an MPI job have nothing to do.
  if (!Communicator::world().is_root()) return 0;
  const ImportConfig& import = config.import;
  const std::string mesh = import.heart_mesh;
  refuse_outputs_over_inputs({options.output, xdmf_beside(options.output)},
                             {mesh.empty() ? "" : mesh + ".pts", mesh.empty() ? "" : mesh + ".elem",
                              mesh.empty() ? "" : mesh + ".lon", import.torso_surface, import.electrodes_csv});
  { const AtomicOutput probe(options.output); }  // a bad output is found before the build, not after it
  const auto start = std::chrono::steady_clock::now();
  spdlog::info("building geometry '{}' (seed {})", config.name, config.seed);
  const Geometry geometry = build_geometry(config, read_geometry_imports(config.import));
  write_geometry(options.output, geometry, to_yaml(config), config.seed);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const auto& line : describe(geometry)) spdlog::info("{}", line);
  spdlog::info("wrote {} (+ .xdmf) in {:.2f} s", options.output, seconds);
  return 0;
}

}  // namespace

Runner register_geometry(CLI::App& app) {
  auto options = std::make_shared<GeometryOptions>();
  CLI::App* command = app.add_subcommand(
      "geometry", "Build a patient's heart node cloud, fibres, segments, torso and electrodes (heart file + XDMF)");
  add_common_options(*command, options->common);
  command->add_option("-o,--output", options->output, "Heart file to write (HDF5), e.g. patient1.h5")->required();
  command->add_option("--nodes", options->nodes, "Target node count (overrides heart.nodes)");
  command->add_option("--spacing", options->spacing_mm, "Lattice spacing in mm instead of a node count (heart.spacing_mm)");
  command->add_option("--seed", options->seed, "Random seed (overrides seed)")->check(seed_range());
  command->add_option("--name", options->name, "Patient name stored in the file (overrides name)");
  command->footer(
      "Without --config the embedded patient1 config is used. Import real meshes with the import.* keys\n"
      "(see docs/geometry.md), e.g. --set import.heart_mesh=heart --set import.torso_surface=torso.obj");
  return [options](const Device&) { return run_geometry(*options); };
}

}  // namespace cardiobo::app
