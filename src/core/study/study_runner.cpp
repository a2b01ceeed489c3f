// The study runner (study_runner.hpp): cases expanded and checked, measured ECGs simulated, every
// case × method of this rank run at once through run_estimations, each run kept in the store as a
// checkpoint and at its end, and the posterior of every finished latent search added.

#include "cardiobo/study/study_runner.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <set>

#include "cardiobo/geometry/cluster_tree.hpp"
#include "cardiobo/geometry/smooth_basis.hpp"
#include "cardiobo/support/counter_rng.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/inference/estimate.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/support/hash.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/geometry/kdtree.hpp"
#include "cardiobo/forward/measurement.hpp"

namespace cardiobo {

namespace {

/// A study heart during the run: its inputs and the tree FH partitions.
struct HeartContext {
  StudyHeartInputs* inputs = nullptr;
  std::optional<ClusterTree> tree;  ///< when an FH method runs
  const Heart& heart() const { return inputs->model.geometry.heart; }
  StudyVae& vae(const std::string& name) const { return inputs->vaes.at(name); }
};

/// The truth's own encode → decode through one VAE: its Dice against the truth and its misfit
/// f = −‖Y_meas − Y(θ)‖², the objective every method maximises.
struct Reconstruction {
  double dice = std::numeric_limits<double>::quiet_NaN();
  double value = std::numeric_limits<double>::quiet_NaN();
};

struct CaseContext {
  StudyCase spec;
  long index = 0;  ///< in the study's case order; seeds derive from it
  HeartContext* heart = nullptr;
  Eigen::VectorXd truth;
  MatrixRM measured;
  /// The truth's own encode → decode through each VAE and decoding of the study's methods, by
  /// reconstruction_key.
  std::map<std::string, Reconstruction> reconstruction;
  double truth_value = std::numeric_limits<double>::quiet_NaN();  ///< f at the truth on the model heart
  double healthy_value = std::numeric_limits<double>::quiet_NaN();  ///< f of no infarct at all
};

/// Checks the hearts' inputs against the study's methods and builds what the methods share.
std::vector<HeartContext> check_hearts(const StudyConfig& study, std::vector<StudyHeartInputs>& hearts) {
  bool needs_tree = false, needs_priors = false;
  for (const StudyMethod& method : study.methods) {
    needs_tree = needs_tree || method.kind == StudyMethodKind::Hierarchy;
    needs_priors = needs_priors || method.kind == StudyMethodKind::BoVae;
  }
  std::vector<HeartContext> contexts;
  for (StudyHeartInputs& inputs : hearts) {
    const StudyHeart& spec = inputs.spec;
    for (const auto& [name, file] : spec.vaes) {
      if (inputs.vaes.count(name) == 0) throw Error("study " + study.name + ": heart " + spec.name + ": VAE " + name + " not loaded");
      if (needs_priors && !inputs.vaes.at(name).priors) {
        throw InputError(file + ": /priors: missing (a training checkpoint); finish `cardiobo train` first");
      }
    }
    for (size_t m = 0; m < study.methods.size(); ++m) {
      if (study.methods[m].refine_bumps > inputs.model.geometry.heart.size()) {
        throw InputError(study.source + ": methods[" + std::to_string(m) + "].refine_bumps: " +
                         std::to_string(study.methods[m].refine_bumps) + " bumps on heart " + spec.name + " of " +
                         std::to_string(inputs.model.geometry.heart.size()) + " nodes");
      }
    }
    if (inputs.measured_on) {
      const StudySimulatedHeart &fine = *inputs.measured_on, &model = inputs.model;
      if (fine.leads != model.leads || fine.samples != model.samples) {
        throw InputError(study.source + ": hearts." + spec.name + ".measure_on: " + spec.measure_on + " records " +
                         std::to_string(fine.samples) + " samples × " + std::to_string(fine.leads) + " leads, the heart " +
                         std::to_string(model.samples) + " × " + std::to_string(model.leads));
      }
    }
    HeartContext context;
    context.inputs = &inputs;
    if (needs_tree) context.tree = average_linkage_tree(inputs.model.geometry.heart.nodes);
    contexts.push_back(std::move(context));
  }
  return contexts;
}

/// The truth θ of @p study_case on @p heart, whichever kind the case is: a coronary occlusion, a
/// given θ (a file's or a blob's), or segments; InputError naming the case when it does not fit
/// the heart.
Eigen::VectorXd case_truth(const StudyConfig& study, const StudyCase& study_case, const Heart& heart) {
  const std::string where = study.source + ": cases: case " + study_case.id + ": ";
  if (study_case.occlusion) {
    try {
      return coronary_theta(heart, *study_case.occlusion);
    } catch (const InputError& error) {
      throw InputError(where + error.what());
    }
  }
  if (study_case.given_theta()) {
    const std::string source = study_case.theta_file.empty() ? "(generated)" : study_case.theta_file;
    if (study_case.theta.size() != heart.size()) {
      throw InputError(where + "theta " + source + " has " + std::to_string(study_case.theta.size()) +
                       " values, heart " + study_case.heart + " " + std::to_string(heart.size()) + " nodes");
    }
    if (!study_case.theta.allFinite()) throw InputError(where + "theta " + source + " holds a value that is not finite");
    return study_case.theta;
  }
  for (int s : study_case.segments) {
    if (segment_fraction(heart, {s}) == 0.0) {
      throw InputError(where + "segment " + std::to_string(s) + " has no nodes on heart " + study_case.heart);
    }
  }
  return infarct_theta(heart, infarct_specification(study_case));
}

/// The study's cases, listed then generated, each checked against its heart.
std::vector<CaseContext> expand_cases(const StudyConfig& study, std::vector<HeartContext>& hearts) {
  std::map<std::string, HeartContext*> by_name;
  std::vector<StudyCase> cases = study.cases;
  for (size_t h = 0; h < hearts.size(); ++h) {
    const std::string& name = hearts[h].inputs->spec.name;
    by_name[name] = &hearts[h];
    try {
      for (StudyCase& generated : generate_segment_cases(hearts[h].heart(), name, study.generator, h)) {
        cases.push_back(std::move(generated));
      }
      for (StudyCase& generated : generate_blob_cases(hearts[h].heart(), name, study.blobs, h)) {
        cases.push_back(std::move(generated));
      }
      for (StudyCase& generated : generate_territory_cases(hearts[h].heart(), name, study.territories, h)) {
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
    const auto heart = by_name.find(c.spec.heart);
    if (heart == by_name.end()) {
      throw InputError(study.source + ": cases: case " + c.spec.id + ": no heart named " + c.spec.heart);
    }
    c.heart = heart->second;
    c.truth = case_truth(study, c.spec, c.heart->heart());
    contexts.push_back(std::move(c));
  }
  return contexts;
}

/// The measured ECGs of @p cases (all of one heart): the truths simulated together on the heart,
/// or on its finer discretisation with θ carried by nearest node, then noise per case.
void measure(std::vector<CaseContext*>& cases, const StudyConfig& study) {
  if (cases.empty()) return;
  StudyHeartInputs& heart = *cases.front()->heart->inputs;
  StudySimulatedHeart& on = heart.measured_on ? *heart.measured_on : heart.model;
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

/// Which reconstruction a method is measured against: its VAE and how it reads θ from it (FS and
/// FH: the heart's default VAE, the paper's mean).
std::string reconstruction_key(const StudyMethod& method) {
  if (method.kind != StudyMethodKind::BoVae) return "default mean";
  return method.vae + " " + to_string(method.decoding);
}

/// For every case of @p cases (all of one heart): the misfit of the truth itself on the model heart
/// and the Dice and misfit of its encode → decode through each VAE and decoding the study's
/// methods use, the fields of all simulated together. A best misfit below the encoding's is the
/// search's miss (its own latent space holds a better point); one at or above the truth's, the
/// objective's (noise and the model's error make another map fit as well as the truth).
void reconstruct(std::vector<CaseContext*>& cases, const StudyConfig& study) {
  if (cases.empty()) return;
  StudyHeartInputs& heart = *cases.front()->heart->inputs;
  std::map<std::string, std::pair<std::string, ThetaDecoding>> readings;  // key → VAE, decoding
  for (const StudyMethod& method : study.methods) {
    const std::string vae = method.kind == StudyMethodKind::BoVae ? method.vae : "default";
    if (heart.vaes.count(vae) == 0) continue;
    readings[reconstruction_key(method)] = {vae, method.kind == StudyMethodKind::BoVae ? method.decoding : ThetaDecoding{}};
  }
  const long n = heart.model.geometry.heart.size(), count = static_cast<long>(cases.size());
  // Columns: each case's truth, then each reading's encodings, then the healthy heart once.
  MatrixRM theta(n, count * (1 + static_cast<long>(readings.size())) + 1);
  for (long c = 0; c < count; ++c) theta.col(c) = cases[static_cast<size_t>(c)]->truth;
  theta.col(theta.cols() - 1).setConstant(kHealthyTheta);
  long column = count;
  for (const auto& [key, reading] : readings) {
    StudyVae& vae = heart.vaes.at(reading.first);
    const VaeNormalisation& normalisation = vae.state.normalisation;
    // One case at a time: the float32 GEMMs round differently for another number of rows, and a
    // case's figures must not depend on which others share its rank.
    for (long c = 0; c < count; ++c) {
      CaseContext& each = *cases[static_cast<size_t>(c)];
      const MatrixRM truth_row = each.truth.transpose();
      const FloatMatrixRM z = vae.engine->encode(normalisation.to_x(truth_row)).mean;
      theta.col(column + c) = decode_theta(*vae.engine, normalisation, z.cast<double>(), reading.second).col(0);
      each.reconstruction[key].dice = compare_with_truth(theta.col(column + c), each.truth).dice;
    }
    column += count;
  }
  const SimulationResult result = heart.model.simulator->run(theta);
  for (long c = 0; c < count; ++c) {
    CaseContext& each = *cases[static_cast<size_t>(c)];
    each.truth_value = ecg_misfit(each.measured, result, c);
    each.healthy_value = ecg_misfit(each.measured, result, theta.cols() - 1);
    long at = count + c;
    for (const auto& entry : readings) {
      each.reconstruction[entry.first].value = ecg_misfit(each.measured, result, at);
      at += count;
    }
  }
}

std::unique_ptr<Estimator> make_estimator(const StudyMethod& method, const StudyConfig& study, CaseContext& c) {
  HeartContext& heart = *c.heart;
  const std::uint64_t seed = derive_seed(study.seed, 1000 + static_cast<std::uint64_t>(c.index));
  switch (method.kind) {
    case StudyMethodKind::BoVae: {
      StudyVae& vae = heart.vae(method.vae);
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
      auto latent = method.composite ? make_composite_latent_estimator(*vae.engine, vae.state.normalisation, bo,
                                                                       c.measured, CompositeModelOptions{})
                                     : make_latent_bo_estimator(*vae.engine, vae.state.normalisation, bo, method.decoding);
      if (method.refine_budget == 0) return latent;
      const Heart& geometry = heart.heart();
      const long budget = method.refine_budget;
      const long bumps = method.refine_bumps;
      return make_two_stage_estimator(std::move(latent), budget, [&geometry, budget, bumps](const EstimatorReport& found) {
        SegmentSearchOptions refine;
        refine.budget = budget;
        // BOBYQA's design then moves each segment (or bump) by the whole span: is it infarct or not.
        refine.initial_step = kInfarctTheta - kHealthyTheta;
        refine.anchor = found.best_theta;
        if (bumps > 0) refine.basis = smooth_bump_basis(geometry, bumps);
        return make_segment_estimator(geometry, refine);
      });
    }
    case StudyMethodKind::Segments:
      return make_segment_estimator(heart.heart(), method.segments);
    case StudyMethodKind::Hierarchy: {
      HierarchySearchOptions options = method.hierarchy;
      options.batch_size = study.batch_size;
      options.seed = seed;
      return make_hierarchy_estimator(heart.heart(), *heart.tree, options);
    }
  }
  throw Error("experiment: unknown method kind");
}

/// What a run's result depends on besides its method: the checksums of its case's measured ECG
/// (which the heart's operators and transfer, measure_on, the noise seed and the device's rounding
/// all shape) and, for BO-VAE, of its VAE's parameters. A study continued on another machine, whose
/// inputs were rebuilt there, goes on only if they came out the same.
std::string run_inputs(const CaseContext& c, const StudyMethod& method) {
  std::string text = "measured=" + hash_text(fnv1a64(c.measured.data(), static_cast<size_t>(c.measured.size()) * sizeof(double)));
  if (method.kind == StudyMethodKind::BoVae) {
    const std::vector<float>& parameters = c.heart->vae(method.vae).state.parameters;
    text += " vae=" + hash_text(fnv1a64(parameters.data(), parameters.size() * sizeof(float)));
  }
  return text;
}

/// A run kept from an earlier start belongs to the study only if it ran the method as it stands
/// on the inputs the study has now (runs written before inputs were recorded carry none and are
/// taken as they are).
void require_same_run(const std::string& where, const StudyRun& earlier, const StudyMethod& method,
                      const std::string& inputs_now) {
  require_same_method(where, earlier, method);
  if (!earlier.inputs.empty() && earlier.inputs != inputs_now) {
    throw InputError(where + ": @inputs: ran on \"" + earlier.inputs + "\", the study's inputs now give \"" +
                     inputs_now + "\" (a heart, VAE or the device changed since); resume on the inputs and device it "
                     "began with, or delete the run to run it again");
  }
}

/// The case's reconstruction through @p run's VAE and the truth's own misfit (computed anew at every
/// start, so a run finished by an earlier version gets them too).
void attach_reconstruction(StudyRun& run, const CaseContext& c, const StudyMethod& method) {
  const auto reconstruction = c.reconstruction.find(reconstruction_key(method));
  if (reconstruction != c.reconstruction.end()) {
    run.vae_reconstruction_dice = reconstruction->second.dice;
    run.vae_reconstruction_value = reconstruction->second.value;
  }
  // Another rank's case has no reconstruction here; its run keeps what that rank stored.
  if (std::isfinite(c.truth_value)) run.truth_value = c.truth_value;
  if (std::isfinite(c.healthy_value)) run.healthy_value = c.healthy_value;
}

/// The record of @p task so far, with the metrics against the truth once it has finished.
StudyRun run_record(const CaseContext& c, const StudyMethod& method, const EstimationTask& task) {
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
  attach_reconstruction(run, c, method);
  run.finished = task.estimator->finished();
  if (run.finished && run.report.best_index >= 0) run.metrics = compare_with_truth(run.report.best_theta, c.truth);
  return run;
}

/// The latent search of a BO-VAE run: its first @p budget evaluations (a refinement stage's follow,
/// whose parameter count may equal d, as K bumps can).
std::pair<MatrixRM, Eigen::VectorXd> latent_evaluations(const EstimatorReport& report, long d, long budget) {
  long count = 0;
  while (count < std::min(budget, report.evaluations()) && report.parameter_count[static_cast<size_t>(count)] == d) {
    ++count;
  }
  MatrixRM points(count, d);
  for (long i = 0; i < count; ++i) {
    for (long k = 0; k < d; ++k) points(i, k) = report.parameters[static_cast<size_t>(i * d + k)];
  }
  return {points, report.values.head(count)};
}

/// P(infarct) for every finished BO-VAE run of @p mine that lacks it (a run finished before a
/// restart included): the best latent θ of each simulated together per heart for the residual
/// that sets the likelihood's scale, then the posterior (latent_posterior.hpp).
void add_uncertainty(const std::vector<CaseContext*>& mine, const StudyConfig& study, StudyRunStore& store) {
  struct Pending {
    CaseContext* c;
    const StudyMethod* method;
    StudyRun run;
    MatrixRM points;
    Eigen::VectorXd values;
  };
  std::map<HeartContext*, std::vector<Pending>> by_heart;
  for (CaseContext* c : mine) {
    for (const StudyMethod& method : study.methods) {
      if (method.kind != StudyMethodKind::BoVae) continue;
      std::optional<StudyRun> run = store.finished(c->spec.id, method.name);
      if (!run || (run->uncertainty && run->uncertainty->temperature == method.posterior_temperature)) continue;
      attach_reconstruction(*run, *c, method);
      const long d = c->heart->vae(method.vae).state.architecture.latent;
      auto [points, values] = latent_evaluations(run->report, d, method.budget);
      if (points.rows() < 2) continue;
      by_heart[c->heart].push_back({c, &method, std::move(*run), std::move(points), std::move(values)});
    }
  }
  for (auto& [heart, pending] : by_heart) {
    MatrixRM best_theta(heart->heart().size(), static_cast<long>(pending.size()));
    for (size_t p = 0; p < pending.size(); ++p) {
      long best = 0;
      pending[p].values.maxCoeff(&best);
      StudyVae& vae = heart->vae(pending[p].method->vae);
      best_theta.col(static_cast<long>(p)) =
          decode_theta(*vae.engine, vae.state.normalisation, pending[p].points.row(best), pending[p].method->decoding).col(0);
    }
    const SimulationResult result = heart->inputs->model.simulator->run(best_theta);
    spdlog::info("uncertainty: the posterior of {} latent search(es) on {}", pending.size(), heart->inputs->spec.name);
    for (size_t p = 0; p < pending.size(); ++p) {
      Pending& item = pending[p];
      StudyVae& vae = heart->vae(item.method->vae);
      const MatrixRM residual = item.c->measured - result.ecg_of(static_cast<long>(p));
      LatentUncertaintyOptions options;
      options.chain.seed = derive_seed(study.seed, 2000 + static_cast<std::uint64_t>(item.c->index));
      options.temperature = item.method->posterior_temperature;
      item.run.uncertainty = latent_uncertainty(
          item.points, item.values, residual,
          [&](const MatrixRM& z) { return decode_theta(*vae.engine, vae.state.normalisation, z, item.method->decoding); },
          options);
      store.save_finished(item.run);
    }
  }
}

/// Runs every unfinished case × method of @p mine to its end, checkpointing as it goes.
void run_cases(const std::vector<CaseContext*>& mine, const StudyConfig& study, StudyRunStore& store,
               const Communicator& comm, const StudyRunOptions& options) {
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
    for (const StudyMethod& method : study.methods) {
      const std::string inputs = run_inputs(*c, method);
      if (std::optional<StudyRun> earlier = store.finished(c->spec.id, method.name)) {
        require_same_run(store.where(c->spec.id, method.name, false), *earlier, method, inputs);
        // A run finished before the misfits were recorded gets them in its file, here, on the
        // rank that has its case's reconstruction.
        if (!std::isfinite(earlier->truth_value) || !std::isfinite(earlier->healthy_value)) {
          attach_reconstruction(*earlier, *c, method);
          store.save_finished(*earlier);
        }
        ++skipped;
        continue;
      }
      Slot slot{c, &method, make_estimator(method, study, *c), std::chrono::steady_clock::now()};
      EstimationTask task;
      task.estimator = slot.estimator.get();
      task.simulator = c->heart->inputs->model.simulator.get();
      task.measured = &c->measured;
      if (const std::optional<StudyRun> earlier = store.checkpoint(c->spec.id, method.name)) {
        require_same_run(store.where(c->spec.id, method.name, true), *earlier, method, inputs);
        task.replay = earlier->report;
        task.seconds = earlier->seconds;
        ++resumed;
      }
      slots.push_back(std::move(slot));
      tasks.push_back(std::move(task));
    }
  }
  spdlog::info("rank {}: {} runs to do ({} resumed from checkpoints), {} finished earlier", comm.rank(), tasks.size(),
               resumed, skipped);

  std::vector<bool> written(tasks.size(), false);
  const auto save = [&](long t, const EstimatorRequest&) {
    Slot& slot = slots[static_cast<size_t>(t)];
    const EstimationTask& task = tasks[static_cast<size_t>(t)];
    if (task.estimator->finished()) {
      if (written[static_cast<size_t>(t)]) return;
      store.save_finished(run_record(*slot.c, *slot.method, task));
      written[static_cast<size_t>(t)] = true;
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - slot.last_checkpoint).count() < options.checkpoint_interval_s) return;
    store.save_checkpoint(run_record(*slot.c, *slot.method, task));
    slot.last_checkpoint = now;
  };
  EstimationRunOptions run_options;
  run_options.max_fields_per_run = options.max_fields_per_run >= 0 ? options.max_fields_per_run : study.max_fields_per_run;
  run_estimations(tasks, run_options, save);
  for (size_t t = 0; t < tasks.size(); ++t) save(static_cast<long>(t), EstimatorRequest{});
}

}  // namespace

std::vector<StudyRun> run_study(const StudyConfig& study, std::vector<StudyHeartInputs>& hearts, StudyRunStore& store,
                                const Communicator& comm, const StudyRunOptions& options) {
  std::vector<HeartContext> heart_contexts = check_hearts(study, hearts);
  std::vector<CaseContext> cases = expand_cases(study, heart_contexts);
  spdlog::info("study {}: {} cases on {} heart(s) × {} methods; {} rank(s)", study.name, cases.size(), hearts.size(),
               study.methods.size(), comm.size());

  std::vector<CaseContext*> mine;
  for (CaseContext& c : cases) {
    if (c.index % comm.size() == comm.rank()) mine.push_back(&c);
  }
  std::map<HeartContext*, std::vector<CaseContext*>> by_heart;
  for (CaseContext* c : mine) by_heart[c->heart].push_back(c);
  for (auto& [heart, heart_cases] : by_heart) {
    measure(heart_cases, study);
    reconstruct(heart_cases, study);
  }
  run_cases(mine, study, store, comm, options);
  add_uncertainty(mine, study, store);

  comm.barrier();
  std::vector<StudyRun> runs;
  if (!comm.is_root()) return runs;
  for (const CaseContext& c : cases) {
    for (const StudyMethod& method : study.methods) {
      std::optional<StudyRun> run = store.finished(c.spec.id, method.name);
      if (!run) throw FileError(store.where(c.spec.id, method.name, false) + ": missing after the study ran (did a rank fail?)");
      attach_reconstruction(*run, c, method);
      runs.push_back(std::move(*run));
    }
  }
  return runs;
}

}  // namespace cardiobo
