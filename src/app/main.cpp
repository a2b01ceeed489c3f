// cardiobo: personalised cardiac electrophysiology by Bayesian optimisation in a VAE latent space.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <string>
#include <thread>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/support/log.hpp"
#include "cardiobo/support/version.hpp"

namespace cardiobo::app {

namespace {

/// CLI11 calls a first word that names no subcommand "A subcommand is required"; say what it is.
std::string unknown_subcommand_or(const CLI::App& app, int argc, char** argv, const std::string& message) {
  if (argc < 2 || argv[1][0] == '-') return message;
  const std::string word = argv[1];
  std::string names;
  for (const CLI::App* command : app.get_subcommands({})) {
    if (command->get_name() == word) return message;
    names += (names.empty() ? "" : ", ") + command->get_name();
  }
  return "unknown subcommand '" + word + "'; one of " + names;
}

/// An argument no option took, when a required option is also missing: CLI11 checks the
/// requirements before the extras, so `geometry --frob` would otherwise say "--output is
/// required" and hide the typo that matters.
std::string unknown_argument_or(const CLI::App& app, const std::string& message) {
  for (const CLI::App* at = &app; at != nullptr;) {
    const std::vector<std::string> extra = at->remaining();
    if (!extra.empty()) {
      return "unknown argument '" + extra.front() + "'" + (at == &app ? "" : " for '" + at->get_name() + "'") +
             " (and " + message + ")";
    }
    const CLI::App* deeper = nullptr;
    for (const CLI::App* sub : at->get_subcommands()) deeper = sub;
    at = deeper;
  }
  return message;
}

}  // namespace

void add_common_options(CLI::App& command, CommonOptions& options, const std::string& config_help,
                        const std::string& set_example) {
  command.add_option("-c,--config", options.config_path, config_help)
      ->check(CLI::ExistingFile);
  command.add_option("--set", options.set_options, "Override a config key: --set " + set_example + " (repeatable)")
      ->take_all();
  add_device_option(command, options.device);
}

void add_forward_model_options(CLI::App& command, CommonOptions& options, const std::string& config_note) {
  add_common_options(command, options,
                     "Forward-model config (default: the embedded configs/simulation.yaml)" + config_note,
                     "time.duration_ms=150");
}

Runner when_parsed(const CLI::App* command, Runner mine, Runner others) {
  return [command, mine = std::move(mine), others = std::move(others)](const Device& device) {
    return command->parsed() ? mine(device) : others(device);
  };
}

void add_device_option(CLI::App& command, std::string& request) {
  command.add_option("--device", request, "Compute device: auto, cpu or cuda")->capture_default_str();
}

void refuse_outputs_over_inputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs) {
  std::error_code ec;
  for (const std::string& output : outputs) {
    if (output.empty() || !std::filesystem::exists(output, ec)) continue;
    for (const std::string& input : inputs) {
      if (!input.empty() && std::filesystem::equivalent(output, input, ec)) {
        throw InputError(output + ": is " + (input == output ? "an input" : input + ", an input") +
                         " of this run; choose another output name");
      }
    }
  }
}

CLI::Validator seed_range() {
  return CLI::Range(0LL, 9'007'199'254'740'991LL);
}

std::string xdmf_beside(const std::string& h5_path) {
  return std::filesystem::path(h5_path).replace_extension(".xdmf").string();
}

std::vector<ConfigOverride> overrides_of(const CommonOptions& options) {
  std::vector<ConfigOverride> overrides;
  for (const auto& text : options.set_options) overrides.push_back(parse_override(text));
  return overrides;
}

ConfigNode load_config(const CommonOptions& options, const std::vector<ConfigOverride>& overrides,
                       DefaultConfig fallback) {
  if (options.config_path.empty()) {
    if (fallback == DefaultConfig::Simulation) {
      return ConfigNode::parse(embedded_default_simulation_config(), "<embedded simulation.yaml>", overrides);
    }
    return ConfigNode::parse(embedded_default_heart_config(), "<embedded patient1.yaml>", overrides);
  }
  return ConfigNode::load(options.config_path, overrides);
}

std::string config_folder(const CommonOptions& options) {
  if (options.config_path.empty()) return "";
  auto slash = options.config_path.find_last_of('/');
  return slash == std::string::npos ? "." : options.config_path.substr(0, slash);
}

}  // namespace cardiobo::app

namespace {

/// The device of the subcommand that runs (its deepest parsed sub-subcommand's --device),
/// resolved once for the whole run and logged; the CPU for a subcommand without --device.
cardiobo::Device device_of(const CLI::App& command, int local_rank) {
  const CLI::App* selected = &command;
  for (bool deeper = true; deeper;) {
    deeper = false;
    for (const CLI::App* sub : selected->get_subcommands()) {
      selected = sub;
      deeper = true;
      break;
    }
  }
  for (const CLI::App* at = selected; at != nullptr; at = at->get_parent()) {
    if (const CLI::Option* option = at->get_option_no_throw("--device")) {
      const cardiobo::Device device = cardiobo::resolve_device(option->as<std::string>(), local_rank);
      spdlog::info("device: {}", device.description);
      return device;
    }
  }
  return cardiobo::cpu_device();
}

/// Prints the one line of an error and ends with @p code. Under MPI the other ranks may be waiting
/// for this one in a collective, so the whole job is aborted. A rank other than 0 first waits a
/// moment: an error every rank meets alike (a bad input) is then printed by rank 0 alone, whose
/// abort ends the others before they print it again.
int fail(const cardiobo::Communicator& world, const char* kind, const std::string& message, int code) {
  if (world.is_root()) {
    cardiobo::report_error(message, kind);
  } else {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    cardiobo::report_rank_error(world.rank(), message, kind);
  }
  if (world.size() == 1) return code;
  world.abort(code);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cardiobo;
#if defined(__GLIBC__)
  // Large blocks stay in the heap once freed, so that the results of a simulator run again and
  // again (an optimiser's batches, the benchmarks) reuse pages already mapped: glibc would map
  // each block above 32 MB afresh and fault every page in again (a 50 MB ECG record: 140 ms
  // fresh, 2.2 ms reused on the 2-core CI machine; docs/performance.md).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
  // Open MPI's own message for this is 20 lines and an abort, on every task.
  if (const std::string problem = launch_problem(); !problem.empty()) {
    const char* task = std::getenv("SLURM_PROCID");
    if (task == nullptr || std::string(task) == "0") report_error(problem);
    return 1;
  }
  MpiSession mpi(&argc, &argv);
  const Communicator world = Communicator::world();

  CLI::App app{"cardiobo " + std::string(version_string()) +
               ": estimate cardiac tissue excitability from body-surface ECG (BO in a VAE latent space)"};
  // The MPI library and whether srun must be told --mpi=pmix are what jobs/common.sh launches by.
  app.set_version_flag("--version", [] {
    const std::string library = mpi_library();
    return std::string("cardiobo ") + version_string() + " (commit " + source_commit() + ")" +
           (built_with_cuda() ? " (CUDA)" : " (CPU only)") + (built_with_mpi() ? " (MPI)" : "") +
           (library.empty() ? "" : " (" + library + (mpi_needs_pmix_under_srun() ? "; srun needs --mpi=pmix" : "") + ")");
  });
  app.require_subcommand(1);
  app.fallthrough();  // --verbose and --quiet may also follow the subcommand
  bool verbose = false, quiet = false;
  app.add_flag("-v,--verbose", verbose, "More log output (debug level)");
  app.add_flag("-q,--quiet", quiet, "Warnings and errors only");
  std::map<CLI::App*, app::Runner> runners;
  auto add = [&](app::Runner (*registrar)(CLI::App&)) {
    const size_t before = app.get_subcommands({}).size();
    app::Runner runner = registrar(app);
    auto all = app.get_subcommands({});
    if (all.size() > before) runners[all.back()] = std::move(runner);
  };
  add(app::register_geometry);
  add(app::register_info);
  add(app::register_export);
  add(app::register_prepare);
  add(app::register_simulate);
  add(app::register_bench);
  add(app::register_synth);
  add(app::register_ecg);
  add(app::register_dataset);
  add(app::register_train);
  add(app::register_encode);
  add(app::register_decode);
  add(app::register_estimate);
  add(app::register_experiment);
  add(app::register_calibrate);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --help-all, --version
    return world.is_root() ? app.exit(e) : 0;
  } catch (const CLI::RequiredError& e) {
    const std::string subcommand = app::unknown_subcommand_or(app, argc, argv, e.what());
    const std::string message = subcommand != e.what() ? subcommand : app::unknown_argument_or(app, e.what());
    if (world.is_root()) cardiobo::report_error(message + " (see --help)");
    return 2;
  } catch (const CLI::ParseError& e) {
    // The same one-line form as every other error; --help says what is accepted.
    if (world.is_root()) cardiobo::report_error(app::unknown_subcommand_or(app, argc, argv, e.what()) + " (see --help)");
    return 2;
  }
  configure_logging(quiet ? Verbosity::Quiet : (verbose ? Verbosity::Verbose : Verbosity::Normal), world.rank());
  try {
    for (auto& [command, runner] : runners) {
      if (command->parsed()) return runner(device_of(*command, world.local_rank()));
    }
    return 2;
  } catch (const ReportedOnAnotherRank&) {
    return 1;
  } catch (const Error& e) {
    // One line, naming the file and field, for every error the user can fix.
    return fail(world, "error", e.what(), 1);
  } catch (const std::exception& e) {
    return fail(world, "internal error", e.what(), 3);
  }
}
