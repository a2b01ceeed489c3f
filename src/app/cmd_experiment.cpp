// cardiobo experiment: runs a study (docs/study.md). Reads and checks everything first (hearts,
// VAEs, cases, methods), simulates each case's measured ECG, then runs every case × method of this
// rank at once through the library's estimation driver (run_estimations), which simulates the
// fields they ask for together, one ensemble run per heart. Each run checkpoints to
// DIR/runs/<case>/<method>.checkpoint.h5 and ends in DIR/runs/<case>/<method>.h5; a restart skips
// finished runs and replays checkpointed ones. Rank 0 then writes results.h5, results.csv and
// summary.md.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include "app/app.hpp"
#include "cardiobo/cluster_tree.hpp"
#include "cardiobo/comm.hpp"
#include "cardiobo/counter_rng.hpp"
#include "cardiobo/error.hpp"
#include "cardiobo/estimate.hpp"
#include "cardiobo/estimator.hpp"
#include "cardiobo/forward_model.hpp"
#include "cardiobo/hash.hpp"
#include "cardiobo/infarct.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/study_config.hpp"
#include "cardiobo/io/study_file.hpp"
#include "cardiobo/io/vae_file.hpp"
#include "cardiobo/kdtree.hpp"
#include "cardiobo/study.hpp"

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

/// One simulated heart: its geometry and ensemble simulator.
struct SimulatedHeart {
  Geometry geometry;
  std::unique_ptr<EnsembleSimulator> simulator;
  long samples = 0, leads = 0;
};

SimulatedHeart load_simulated_heart(const std::string& path, const ForwardConfig& config, const Device& device) {
  SimulatedHeart heart;
  heart.geometry = read_geometry(path);
  const SimulationProblem problem = make_problem(heart.geometry.heart, read_prepared(path), config);
  heart.simulator = make_ensemble_simulator(device, problem, Precision::Float32);
  heart.leads = problem.leads();
  heart.samples = problem.steps() / problem.steps_per_sample() + 1;
  return heart;
}

/// A study heart with everything its methods need.
struct HeartContext {
  StudyHeart spec;
  SimulatedHeart model;
  std::optional<SimulatedHeart> measured_on;  ///< the finer discretisation (measure_on)
  std::map<std::string, VaeFile> vaes;
  std::map<std::string, std::unique_ptr<VaeEngine>> decoders;
  std::optional<ClusterTree> tree;  ///< when an FH method runs
};

struct CaseContext {
  StudyCase spec;
  long index = 0;  ///< in the study's case order; seeds derive from it
  HeartContext* heart = nullptr;
  Eigen::VectorXd truth;
  MatrixRM measured;
  std::map<std::string, double> reconstruction_dice;  ///< by VAE name
};

std::string run_path(const std::string& output, const std::string& case_id, const std::string& method) {
  return (fs::path(output) / "runs" / case_id / (method + ".h5")).string();
}
std::string checkpoint_path(const std::string& output, const std::string& case_id, const std::string& method) {
  return (fs::path(output) / "runs" / case_id / (method + ".checkpoint.h5")).string();
}

/// The measured ECGs of @p cases (all of one heart): the truths simulated together on the heart,
/// or on its finer discretisation with θ carried by nearest node, then noise per case.
void measure(std::vector<CaseContext*>& cases, const StudyConfig& study) {
  if (cases.empty()) return;
  HeartContext& heart = *cases.front()->heart;
  SimulatedHeart& on = heart.measured_on ? *heart.measured_on : heart.model;
  MatrixRM theta(on.geometry.heart.size(), static_cast<long>(cases.size()));
  std::optional<KdTree> coarse;
  if (heart.measured_on) coarse.emplace(heart.model.geometry.heart.nodes);
  for (size_t c = 0; c < cases.size(); ++c) {
    if (!coarse) {
      theta.col(static_cast<long>(c)) = cases[c]->truth;
      continue;
    }
    for (long i = 0; i < theta.rows(); ++i) {
      const long nearest = coarse->nearest(on.geometry.heart.nodes.row(i).transpose()).first;
      theta(i, static_cast<long>(c)) = cases[c]->truth(nearest);
    }
  }
  const SimulationResult result = on.simulator->run(theta);
  for (size_t c = 0; c < cases.size(); ++c) {
    MatrixRM ecg = result.ecg_of(static_cast<long>(c));
    add_measurement_noise(ecg, study.snr_db, derive_seed(study.seed, static_cast<std::uint64_t>(cases[c]->index)));
    cases[c]->measured = std::move(ecg);
  }
}

/// Dice of the truth's own encode → decode through each of @p heart's VAEs, by name.
std::map<std::string, double> reconstruction_dice(HeartContext& heart, const Eigen::VectorXd& truth) {
  std::map<std::string, double> dice;
  const MatrixRM truth_row = truth.transpose();
  for (auto& [name, engine] : heart.decoders) {
    const VaeNormalisation& normalisation = heart.vaes.at(name).state.normalisation;
    const FloatMatrixRM z = engine->encode(normalisation.to_x(truth_row)).mean;
    const MatrixRM theta = decode_theta(*engine, normalisation, z.cast<double>());
    dice[name] = compare_with_truth(theta.col(0), truth).dice;
  }
  return dice;
}

std::unique_ptr<Estimator> make_estimator(const StudyMethod& method, const StudyConfig& study, CaseContext& c) {
  HeartContext& heart = *c.heart;
  const std::uint64_t seed = derive_seed(study.seed, 1000 + static_cast<std::uint64_t>(c.index));
  switch (method.kind) {
    case StudyMethodKind::BoVae: {
      const VaeFile& vae = heart.vaes.at(method.vae);
      EstimateOptions options;
      options.acquisition = method.acquisition;
      options.budget = method.budget;
      options.batch_size = study.batch_size;
      options.seed = seed;
      options.gp_refit_every = method.gp_refit_every;
      options.gp_random_starts = method.gp_random_starts;
      options.gp_noise_min = method.gp_noise_min;
      const long d = vae.state.architecture.latent;
      options.initial_points = method.initial_points > 0 ? method.initial_points : default_initial_points(d);
      const BayesOptOptions bo = make_estimate_bayes_opt_options(options, *vae.priors, d);
      auto latent = method.composite
                        ? make_composite_latent_estimator(*heart.decoders.at(method.vae), vae.state.normalisation, bo,
                                                          c.measured, CompositeModelOptions{})
                        : make_latent_bo_estimator(*heart.decoders.at(method.vae), vae.state.normalisation, bo);
      if (method.refine_budget == 0) return latent;
      const Heart& geometry = heart.model.geometry.heart;
      const long budget = method.refine_budget;
      return make_two_stage_estimator(std::move(latent), budget, [&geometry, budget](const EstimatorReport& found) {
        SegmentSearchOptions refine;
        refine.budget = budget;
        // BOBYQA's design then moves each segment by the whole span: is it infarct or not.
        refine.initial_step = kInfarctTheta - kHealthyTheta;
        refine.anchor = found.best_theta;
        return make_segment_estimator(geometry, refine);
      });
    }
    case StudyMethodKind::Segments:
      return make_segment_estimator(heart.model.geometry.heart, method.segments);
    case StudyMethodKind::Hierarchy: {
      HierarchySearchOptions options = method.hierarchy;
      options.batch_size = study.batch_size;
      options.seed = seed;
      return make_hierarchy_estimator(heart.model.geometry.heart, *heart.tree, options);
    }
  }
  throw Error("experiment: unknown method kind");
}

/// Loads the hearts and VAEs and expands the cases; every check before any simulation.
std::vector<CaseContext> set_up(const StudyConfig& study, const ForwardConfig& config, const Device& device,
                                std::vector<std::unique_ptr<HeartContext>>& hearts) {
  bool needs_tree = false, needs_priors = false;
  for (const StudyMethod& method : study.methods) {
    needs_tree = needs_tree || method.kind == StudyMethodKind::Hierarchy;
    needs_priors = needs_priors || method.kind == StudyMethodKind::BoVae;
  }
  std::map<std::string, HeartContext*> by_name;
  for (const StudyHeart& spec : study.hearts) {
    auto heart = std::make_unique<HeartContext>();
    heart->spec = spec;
    heart->model = load_simulated_heart(spec.heart_file, config, device);
    const HeartIdentity identity = heart_identity(heart->model.geometry.heart);
    for (const auto& [name, file] : spec.vaes) {
      VaeFile vae = read_vae_file(file);
      require_same_heart(file, vae, identity);
      if (needs_priors && !vae.priors) {
        throw InputError(file + ": /priors: missing (a training checkpoint); finish `cardiobo train` first");
      }
      auto engine = make_vae_engine(device, vae.state.architecture, Precision::Float32, vae.adam);
      engine->set_parameters(vae.state.parameters);
      heart->decoders[name] = std::move(engine);
      heart->vaes.emplace(name, std::move(vae));
    }
    if (!spec.measure_on.empty()) {
      heart->measured_on = load_simulated_heart(spec.measure_on, config, device);
      if (heart->measured_on->leads != heart->model.leads || heart->measured_on->samples != heart->model.samples) {
        throw InputError(study.source + ": hearts." + spec.name + ".measure_on: " + spec.measure_on + " records " +
                         std::to_string(heart->measured_on->samples) + " samples × " +
                         std::to_string(heart->measured_on->leads) + " leads, the heart " +
                         std::to_string(heart->model.samples) + " × " + std::to_string(heart->model.leads));
      }
    }
    if (needs_tree) heart->tree = average_linkage_tree(heart->model.geometry.heart.nodes);
    by_name[spec.name] = heart.get();
    hearts.push_back(std::move(heart));
  }

  std::vector<StudyCase> cases = study.cases;
  for (size_t h = 0; h < hearts.size(); ++h) {
    try {
      for (StudyCase& generated :
           generate_segment_cases(hearts[h]->model.geometry.heart, hearts[h]->spec.name, study.generator, h)) {
        cases.push_back(std::move(generated));
      }
    } catch (const InputError& error) {
      throw InputError(study.source + ": " + error.what());
    }
  }
  std::vector<CaseContext> contexts;
  std::set<std::string> ids;
  for (size_t k = 0; k < cases.size(); ++k) {
    if (!ids.insert(cases[k].id).second) {
      throw InputError(study.source + ": cases: case id " + cases[k].id +
                       " appears twice (a listed case has a generated case's id)");
    }
    CaseContext c;
    c.spec = cases[k];
    c.index = static_cast<long>(k);
    c.heart = by_name.at(c.spec.heart);
    for (int s : c.spec.segments) {
      if (segment_fraction(c.heart->model.geometry.heart, {s}) == 0.0) {
        throw InputError(study.source + ": cases: case " + c.spec.id + ": segment " + std::to_string(s) +
                         " has no nodes on heart " + c.spec.heart);
      }
    }
    c.truth = infarct_theta(c.heart->model.geometry.heart, infarct_specification(c.spec));
    contexts.push_back(std::move(c));
  }
  return contexts;
}

/// The latent search of a BO-VAE run: its evaluations while they had the latent dimension @p d
/// (a refinement stage's follow with 18 parameters each).
std::pair<MatrixRM, Eigen::VectorXd> latent_evaluations(const EstimatorReport& report, long d) {
  long count = 0;
  while (count < report.evaluations() && report.parameter_count[static_cast<size_t>(count)] == d) ++count;
  MatrixRM points(count, d);
  for (long i = 0; i < count; ++i) {
    for (long k = 0; k < d; ++k) points(i, k) = report.parameters[static_cast<size_t>(i * d + k)];
  }
  return {points, report.values.head(count)};
}

/// P(infarct) for every finished BO-VAE run of @p mine that lacks it (a run finished before a
/// restart included): the best latent θ of each simulated together per heart for the residual
/// that sets the likelihood's scale, then the posterior (latent_posterior.hpp).
void add_uncertainty(const std::vector<CaseContext*>& mine, const StudyConfig& study, const std::string& output) {
  struct Pending {
    CaseContext* c;
    const StudyMethod* method;
    std::string path;
    StudyRun run;
    MatrixRM points;
    Eigen::VectorXd values;
  };
  std::map<HeartContext*, std::vector<Pending>> by_heart;
  for (CaseContext* c : mine) {
    for (const StudyMethod& method : study.methods) {
      if (method.kind != StudyMethodKind::BoVae) continue;
      const std::string path = run_path(output, c->spec.id, method.name);
      StudyRun run = read_study_run(path);
      if (!run.finished || run.uncertainty) continue;
      const long d = c->heart->vaes.at(method.vae).state.architecture.latent;
      auto [points, values] = latent_evaluations(run.report, d);
      if (points.rows() < 2) continue;
      by_heart[c->heart].push_back({c, &method, path, std::move(run), std::move(points), std::move(values)});
    }
  }
  for (auto& [heart, pending] : by_heart) {
    MatrixRM best_theta(heart->model.geometry.heart.size(), static_cast<long>(pending.size()));
    for (size_t p = 0; p < pending.size(); ++p) {
      long best = 0;
      pending[p].values.maxCoeff(&best);
      const VaeFile& vae = heart->vaes.at(pending[p].method->vae);
      best_theta.col(static_cast<long>(p)) =
          decode_theta(*heart->decoders.at(pending[p].method->vae), vae.state.normalisation, pending[p].points.row(best)).col(0);
    }
    const SimulationResult result = heart->model.simulator->run(best_theta);
    spdlog::info("uncertainty: the posterior of {} latent search(es) on {}", pending.size(), heart->spec.name);
    for (size_t p = 0; p < pending.size(); ++p) {
      Pending& item = pending[p];
      const VaeFile& vae = heart->vaes.at(item.method->vae);
      VaeEngine& decoder = *heart->decoders.at(item.method->vae);
      const MatrixRM residual = item.c->measured - result.ecg_of(static_cast<long>(p));
      LatentUncertaintyOptions options;
      options.chain.seed = derive_seed(study.seed, 2000 + static_cast<std::uint64_t>(item.c->index));
      item.run.uncertainty = latent_uncertainty(
          item.points, item.values, residual,
          [&](const MatrixRM& z) { return decode_theta(decoder, vae.state.normalisation, z); }, options);
      write_study_run(item.path, item.run);
    }
  }
}

/// What a run's result depends on besides its method: the checksums of its case's measured ECG
/// (which the heart's operators and transfer, measure_on, the noise seed and the device's rounding
/// all shape) and, for BO-VAE, of its VAE's parameters. A study continued on another machine, whose
/// inputs were rebuilt there, goes on only if they came out the same.
std::string run_inputs(const CaseContext& c, const StudyMethod& method) {
  std::string text = "measured=" + hash_text(fnv1a64(c.measured.data(), static_cast<size_t>(c.measured.size()) * sizeof(double)));
  if (method.kind == StudyMethodKind::BoVae) {
    const std::vector<float>& parameters = c.heart->vaes.at(method.vae).state.parameters;
    text += " vae=" + hash_text(fnv1a64(parameters.data(), parameters.size() * sizeof(float)));
  }
  return text;
}

/// A run kept from an earlier start belongs to the study only if its inputs are the ones the study
/// has now (runs written before inputs were recorded carry none and are taken as they are).
void require_same_inputs(const std::string& path, const StudyRun& earlier, const std::string& now) {
  if (!earlier.inputs.empty() && earlier.inputs != now) {
    throw InputError(path + ": @inputs: ran on \"" + earlier.inputs + "\", the study's inputs now give \"" + now +
                     "\" (a heart, VAE or the device changed since); resume on the inputs and device it began "
                     "with, or delete the run to run it again");
  }
}

/// A run kept from an earlier start belongs to the study only if it ran the method as it stands.
void require_same_method(const std::string& path, const StudyRun& earlier, const StudyMethod& method) {
  const std::string now = study_method_options(method);
  if (earlier.options != now) {
    throw InputError(path + ": @options: ran as \"" + earlier.options + "\", the study now says \"" + now +
                     "\"; delete the run (or name the method anew) to run it again");
  }
}

/// The record of @p task so far, with the metrics against the truth once it has finished.
StudyRun finished_run(const CaseContext& c, const StudyMethod& method, const EstimationTask& task) {
  StudyRun run;
  run.case_id = c.spec.id;
  run.heart = c.spec.heart;
  run.method = method.name;
  run.kind = to_string(method.kind);
  run.segments = c.spec.segments;
  run.options = study_method_options(method);
  run.inputs = run_inputs(c, method);
  run.report = task.estimator->report();
  run.seconds = task.seconds;
  run.truth = c.truth;
  run.vae = method.kind == StudyMethodKind::BoVae ? method.vae : "default";
  const auto reconstruction = c.reconstruction_dice.find(run.vae);
  if (reconstruction != c.reconstruction_dice.end()) run.vae_reconstruction_dice = reconstruction->second;
  run.finished = task.estimator->finished();
  if (run.finished && run.report.best_index >= 0) run.metrics = compare_with_truth(run.report.best_theta, c.truth);
  return run;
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
  std::vector<StudyRun> runs;
  long checkpointed = 0;
  for (const fs::path& folder : case_folders) {
    const std::string id = folder.filename().string();
    for (const StudyMethod& method : study.methods) {
      const std::string path = run_path(command.output, id, method.name);
      if (fs::exists(path)) {
        runs.push_back(read_study_run(path));
        require_same_method(path, runs.back(), method);
      }
      checkpointed += fs::exists(checkpoint_path(command.output, id, method.name)) ? 1 : 0;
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
  const StudyConfig study = read_study_config(command.study_file);
  if (command.summarize) return comm.is_root() ? summarize_finished_runs(command, study) : 0;
  std::vector<ConfigOverride> overrides;
  for (const std::string& text : study.simulation_set) overrides.push_back(parse_override(text));
  for (const ConfigOverride& o : overrides_of(command.common)) overrides.push_back(o);
  const ForwardConfig config = read_forward_config(load_config(command.common, overrides, DefaultConfig::Simulation));

  std::vector<std::unique_ptr<HeartContext>> hearts;
  std::vector<CaseContext> cases = set_up(study, config, device, hearts);
  fs::create_directories(fs::path(command.output) / "runs");
  spdlog::info("study {}: {} cases on {} heart(s) × {} methods; {} rank(s)", study.name, cases.size(), hearts.size(),
               study.methods.size(), comm.size());

  // This rank's cases: every size-th, so each rank gets a share of every heart.
  std::vector<CaseContext*> mine;
  for (CaseContext& c : cases) {
    if (c.index % comm.size() == comm.rank()) mine.push_back(&c);
  }
  std::map<HeartContext*, std::vector<CaseContext*>> by_heart;
  for (CaseContext* c : mine) by_heart[c->heart].push_back(c);
  for (auto& [heart, heart_cases] : by_heart) {
    measure(heart_cases, study);
    for (CaseContext* c : heart_cases) c->reconstruction_dice = reconstruction_dice(*heart, c->truth);
  }

  struct Slot {
    CaseContext* c;
    const StudyMethod* method;
    std::unique_ptr<Estimator> estimator;
    std::chrono::steady_clock::time_point last_checkpoint;
  };
  std::vector<Slot> slots;
  std::vector<EstimationTask> tasks;
  long skipped = 0, resumed = 0;
  for (CaseContext* c : mine) {
    fs::create_directories(fs::path(command.output) / "runs" / c->spec.id);
    for (const StudyMethod& method : study.methods) {
      const std::string done = run_path(command.output, c->spec.id, method.name);
      if (fs::exists(done)) {
        const StudyRun earlier = read_study_run(done);
        require_same_method(done, earlier, method);
        require_same_inputs(done, earlier, run_inputs(*c, method));
        ++skipped;
        continue;
      }
      Slot slot{c, &method, make_estimator(method, study, *c), std::chrono::steady_clock::now()};
      EstimationTask task;
      task.estimator = slot.estimator.get();
      task.simulator = c->heart->model.simulator.get();
      task.measured = &c->measured;
      const std::string checkpoint = checkpoint_path(command.output, c->spec.id, method.name);
      if (fs::exists(checkpoint)) {
        const StudyRun earlier = read_study_run(checkpoint);
        require_same_method(checkpoint, earlier, method);
        require_same_inputs(checkpoint, earlier, run_inputs(*c, method));
        task.replay = earlier.report;
        task.seconds = earlier.seconds;
        ++resumed;
      }
      slots.push_back(std::move(slot));
      tasks.push_back(std::move(task));
    }
  }
  spdlog::info("rank {}: {} runs to do ({} resumed from checkpoints), {} finished earlier", comm.rank(), tasks.size(),
               resumed, skipped);

  std::vector<bool> written(tasks.size(), false);
  const auto save = [&](long t) {
    Slot& slot = slots[static_cast<size_t>(t)];
    const EstimationTask& task = tasks[static_cast<size_t>(t)];
    const std::string& id = slot.c->spec.id;
    if (task.estimator->finished()) {
      if (written[static_cast<size_t>(t)]) return;
      write_study_run(run_path(command.output, id, slot.method->name), finished_run(*slot.c, *slot.method, task));
      fs::remove(checkpoint_path(command.output, id, slot.method->name));
      written[static_cast<size_t>(t)] = true;
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - slot.last_checkpoint).count() < command.checkpoint_interval_s) return;
    write_study_run(checkpoint_path(command.output, id, slot.method->name), finished_run(*slot.c, *slot.method, task));
    slot.last_checkpoint = now;
  };
  EstimationRunOptions run_options;
  run_options.max_fields_per_run = command.max_fields_per_run >= 0 ? command.max_fields_per_run : study.max_fields_per_run;
  run_estimations(tasks, run_options, save);
  for (size_t t = 0; t < tasks.size(); ++t) save(static_cast<long>(t));
  add_uncertainty(mine, study, command.output);

  comm.barrier();
  if (!comm.is_root()) return 0;
  std::vector<StudyRun> runs;
  for (const CaseContext& c : cases) {
    for (const StudyMethod& method : study.methods) {
      const std::string path = run_path(command.output, c.spec.id, method.name);
      if (!fs::exists(path)) throw FileError(path + ": missing after the study ran (did a rank fail?)");
      runs.push_back(read_study_run(path));
    }
  }
  std::vector<StudyHeartGeometry> geometries;
  for (const auto& heart : hearts) geometries.push_back({heart->spec.name, &heart->model.geometry.heart});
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
