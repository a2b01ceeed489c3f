#pragma once
// The cardiobo command line: each subcommand registers itself on the CLI11 app and runs only
// through the library API.

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "cardiobo/support/device.hpp"
#include "cardiobo/io/config_reader.hpp"

namespace cardiobo::app {

/// Options every subcommand has.
struct CommonOptions {
  std::string config_path;               ///< --config; empty: the embedded default
  std::vector<std::string> set_options;  ///< --set key.path=value, in order
  std::string device = "auto";           ///< --device
};

/// Adds --device to @p command, storing into @p request. main() resolves the request of the
/// subcommand that runs, once, before it starts (resolve_device), logs it and hands it to the runner.
void add_device_option(CLI::App& command, std::string& request);

/// Adds --config, --set and --device to @p command, storing into @p options; @p config_help
/// says what --config defaults to.
void add_common_options(CLI::App& command, CommonOptions& options,
                        const std::string& config_help = "YAML config (default: the embedded patient1 config)",
                        const std::string& set_example = "heart.lv.wall_mm=12");

/// add_common_options for the commands that read the forward-model config (configs/simulation.yaml);
/// @p config_note follows the --config help.
void add_forward_model_options(CLI::App& command, CommonOptions& options, const std::string& config_note = "");

/// InputError "<output>: is <input>, an input of this run; choose another output name" when any
/// of @p outputs is the same file as any of @p inputs — the same file, through links and other
/// spellings of its path (std::filesystem::equivalent), not just the same name. Empty paths and
/// outputs that do not exist yet are skipped. Every command calls it before it writes.
void refuse_outputs_over_inputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs);

/// The XDMF written beside an HDF5 output ("<stem>.xdmf"): an output too.
std::string xdmf_beside(const std::string& h5_path);

/// The check of every --seed: an integer in [0, 2⁵³ − 1], the range the configs' seed keys take
/// (a negative seed would wrap silently into an unsigned one, and /meta@seed is signed).
CLI::Validator seed_range();

/// --set values as overrides (ConfigError for a malformed one).
std::vector<ConfigOverride> overrides_of(const CommonOptions& options);

/// Which embedded config a subcommand falls back to without --config.
enum class DefaultConfig { Heart, Simulation };

/// The config tree the subcommand reads: the file given, or the embedded default.
ConfigNode load_config(const CommonOptions& options, const std::vector<ConfigOverride>& overrides,
                       DefaultConfig fallback = DefaultConfig::Heart);

/// Folder that relative paths inside the config are resolved against.
std::string config_folder(const CommonOptions& options);

/// Runs the selected subcommand on the device main() resolved (the CPU for one without --device).
using Runner = std::function<int(const Device& device)>;

/// Subcommand registrations; each returns the function that runs it when selected.
Runner register_geometry(CLI::App& app);
Runner register_info(CLI::App& app);
Runner register_export(CLI::App& app);
Runner register_prepare(CLI::App& app);
Runner register_simulate(CLI::App& app);
Runner register_bench(CLI::App& app);
Runner register_synth(CLI::App& app);
Runner register_ecg(CLI::App& app);
Runner register_dataset(CLI::App& app);

/// The runner of a subcommand beside others: @p mine when @p command was parsed, else @p others.
Runner when_parsed(const CLI::App* command, Runner mine, Runner others);

/// Adds `bench train` (src/app/cmd_bench_train.cpp) to @p bench; the runner it returns runs it
/// when selected and @p others (the other bench subcommands) otherwise.
Runner add_bench_train(CLI::App& bench, Runner others);
/// Adds `bench integrator` (src/app/cmd_bench_integrator.cpp), chained as add_bench_train.
Runner add_bench_integrator(CLI::App& bench, Runner others);
Runner register_train(CLI::App& app);
Runner register_encode(CLI::App& app);
Runner register_decode(CLI::App& app);
Runner register_estimate(CLI::App& app);
Runner register_experiment(CLI::App& app);
Runner register_calibrate(CLI::App& app);

}  // namespace cardiobo::app
