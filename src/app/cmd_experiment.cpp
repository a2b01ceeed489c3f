// cardiobo experiment: runs a study (docs/study.md). Reads the study, its hearts and VAEs, and
// hands them to the library's study runner (study_runner.hpp) with the study folder as the store of
// its runs: DIR/runs/<case>/<method>.checkpoint.h5 while a run goes on, DIR/runs/<case>/<method>.h5
// once finished, so that a restart skips finished runs and replays checkpointed ones. Rank 0 then
// writes results.h5, results.csv and summary.md.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>

#include "app/app.hpp"
#include "cardiobo/support/comm.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/io/study_config.hpp"
#include "cardiobo/io/study_file.hpp"
#include "cardiobo/io/vae_file.hpp"
#include "cardiobo/study/study_runner.hpp"

namespace cardiobo::app {

namespace {

namespace fs = std::filesystem;

struct ExperimentCommandOptions {
  CommonOptions common;
  std::string study_file, output;
  double checkpoint_interval_s = 10.0;
  long max_fields_per_run = -1;  ///< -1: the study's
  bool summarize = false;
};

StudySimulatedHeart load_simulated_heart(const std::string& path, const ForwardConfig& config, const Device& device) {
  StudySimulatedHeart heart;
  heart.geometry = read_geometry(path);
  const SimulationProblem problem = make_problem(heart.geometry.heart, read_prepared(path), config);
  heart.simulator = make_ensemble_simulator(device, problem, Precision::Float32);
  heart.leads = problem.leads();
  heart.samples = problem.steps() / problem.steps_per_sample() + 1;
  return heart;
}

/// The study's hearts, their finer twins and VAEs, each VAE checked to be trained for its heart.
std::vector<StudyHeartInputs> load_study_hearts(const StudyConfig& study, const ForwardConfig& config,
                                                const Device& device) {
  std::vector<StudyHeartInputs> hearts;
  for (const StudyHeart& spec : study.hearts) {
    StudyHeartInputs heart;
    heart.spec = spec;
    heart.model = load_simulated_heart(spec.heart_file, config, device);
    const HeartIdentity identity = heart_identity(heart.model.geometry.heart);
    for (const auto& [name, file] : spec.vaes) {
      VaeFile vae = read_vae_file(file);
      require_same_heart(file, vae, identity);
      StudyVae loaded;
      loaded.engine = make_vae_engine(device, vae.state.architecture, Precision::Float32, vae.adam);
      loaded.engine->set_parameters(vae.state.parameters);
      loaded.state = std::move(vae.state);
      loaded.priors = std::move(vae.priors);
      heart.vaes.emplace(name, std::move(loaded));
    }
    if (!spec.measure_on.empty()) heart.measured_on = load_simulated_heart(spec.measure_on, config, device);
    hearts.push_back(std::move(heart));
  }
  return hearts;
}

/// The θ of every case given by a file, read for its heart (read_theta: a θ file, an estimate, a
/// simulation or a synthesised measurement; one field).
void read_case_thetas(StudyConfig& study, const std::vector<StudyHeartInputs>& hearts) {
  for (StudyCase& study_case : study.cases) {
    if (study_case.theta_file.empty()) continue;
    const auto heart = std::find_if(hearts.begin(), hearts.end(),
                                    [&](const StudyHeartInputs& h) { return h.spec.name == study_case.heart; });
    if (heart == hearts.end()) continue;  // run_study names the missing heart
    const MatrixRM theta = read_theta(study_case.theta_file, heart_identity(heart->model.geometry.heart));
    if (theta.cols() != 1) {
      throw InputError(study.source + ": cases: case " + study_case.id + ": theta " + study_case.theta_file +
                       " holds " + std::to_string(theta.cols()) + " θ fields; a case takes one");
    }
    study_case.theta = theta.col(0);
  }
}

/// results.csv and summary.md of the runs finished so far in DIR/runs, read as they are: where a
/// study stands while it runs, or after its allocation ended. No heart or VAE is read, so
/// results.h5 (which holds the hearts) is left as it is.
int summarize_finished_runs(const ExperimentCommandOptions& command, const StudyConfig& study) {
  const fs::path runs_folder = fs::path(command.output) / "runs";
  if (!fs::is_directory(runs_folder)) throw FileError(runs_folder.string() + ": no runs (has the study started here?)");
  std::vector<fs::path> case_folders;
  for (const auto& entry : fs::directory_iterator(runs_folder)) {
    if (entry.is_directory()) case_folders.push_back(entry.path());
  }
  std::sort(case_folders.begin(), case_folders.end());
  StudyRunFolder store(command.output);
  std::vector<StudyRun> runs;
  long checkpointed = 0;
  for (const fs::path& folder : case_folders) {
    const std::string id = folder.filename().string();
    for (const StudyMethod& method : study.methods) {
      if (std::optional<StudyRun> run = store.finished(id, method.name)) {
        require_same_method(store.where(id, method.name, false), *run, method);
        runs.push_back(std::move(*run));
      }
      checkpointed += fs::exists(store.where(id, method.name, true)) ? 1 : 0;
    }
  }
  if (runs.empty()) throw FileError(runs_folder.string() + ": no finished run of the study's methods yet");
  const fs::path out(command.output);
  write_study_csv((out / "results.csv").string(), runs);
  write_study_summary((out / "summary.md").string(), study, runs);
  spdlog::info("study {}: {} finished runs in {} case folders ({} checkpointed, unfinished); wrote {}/results.csv, "
               "summary.md", study.name, runs.size(), case_folders.size(), checkpointed, command.output);
  return 0;
}

int run_experiment(const ExperimentCommandOptions& command, const Device& device) {
  const auto start = std::chrono::steady_clock::now();
  const Communicator comm = Communicator::world();
  StudyConfig study = read_study_config(command.study_file);
  if (command.summarize) return comm.is_root() ? summarize_finished_runs(command, study) : 0;
  std::vector<ConfigOverride> overrides;
  for (const std::string& text : study.simulation_set) overrides.push_back(parse_override(text));
  for (const ConfigOverride& o : overrides_of(command.common)) overrides.push_back(o);
  const ForwardConfig config = read_forward_config(load_config(command.common, overrides, DefaultConfig::Simulation));

  std::vector<StudyHeartInputs> hearts = load_study_hearts(study, config, device);
  read_case_thetas(study, hearts);
  StudyRunFolder store(command.output);
  StudyRunOptions options;
  options.checkpoint_interval_s = command.checkpoint_interval_s;
  options.max_fields_per_run = command.max_fields_per_run;
  const std::vector<StudyRun> runs = run_study(study, hearts, store, comm, options);
  if (!comm.is_root()) return 0;

  std::vector<StudyHeartGeometry> geometries;
  for (const StudyHeartInputs& heart : hearts) geometries.push_back({heart.spec.name, &heart.model.geometry.heart});
  const fs::path out(command.output);
  write_study_results((out / "results.h5").string(), study, geometries, runs);
  write_study_csv((out / "results.csv").string(), runs);
  write_study_summary((out / "summary.md").string(), study, runs);
  spdlog::info("study {} done in {:.1f} s: wrote {}/results.h5, results.csv, summary.md", study.name,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), command.output);
  return 0;
}

}  // namespace

Runner register_experiment(CLI::App& app) {
  auto options = std::make_shared<ExperimentCommandOptions>();
  CLI::App* command = app.add_subcommand(
      "experiment", "Run a study: every case × method (BO-VAE, FS, FH) with metrics, paired tests and figures' data");
  add_forward_model_options(*command, options->common, "; the study's `simulation:` keys and --set apply on top");
  command->add_option("study", options->study_file, "Study YAML (docs/study.md), e.g. configs/experiments/ci.yaml")
      ->required();
  command->add_option("-o,--output", options->output, "Folder for runs/, results.h5, results.csv and summary.md")
      ->required();
  command->add_option("--checkpoint-interval", options->checkpoint_interval_s,
                      "Seconds between a run's checkpoints (a finished run is always written)")
      ->capture_default_str();
  command->add_option("--max-fields-per-run", options->max_fields_per_run,
                      "Cap on the fields simulated together (0: all pending fields of a heart; default: the study's)");
  command->add_flag("--summarize", options->summarize,
                    "Only write results.csv and summary.md of the runs finished so far (nothing is run; no heart "
                    "or VAE is read)");
  command->footer("Run again with the same arguments to resume: finished case × method runs are skipped and\n"
                  "checkpointed ones replayed. Under mpirun the cases are spread over the ranks (a shared folder).");
  return [options](const Device& device) { return run_experiment(*options, device); };
}

}  // namespace cardiobo::app
