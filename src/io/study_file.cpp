// The files of `cardiobo experiment` (io/study_file.hpp).

#include "cardiobo/io/study_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/atomic_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/inference/recalibration.hpp"
#include "cardiobo/study/stats.hpp"
#include "io/uncertainty_group.hpp"

namespace cardiobo {

namespace {

constexpr std::int64_t kStudySchemaVersion = 1;

std::vector<double> as_vector(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

std::string join(const std::vector<int>& values, const char* separator) {
  std::string text;
  for (size_t i = 0; i < values.size(); ++i) text += (i ? separator : "") + std::to_string(values[i]);
  return text;
}

template <class T>
std::vector<std::int64_t> as_int64(const std::vector<T>& values) {
  return std::vector<std::int64_t>(values.begin(), values.end());
}

void write_hierarchy(h5::File& file, const std::string& group, const std::vector<HierarchyDecision>& decisions) {
  file.create_group(group);
  std::vector<std::int64_t> level, partition, nodes, split;
  std::vector<double> theta;
  for (const HierarchyDecision& d : decisions) {
    level.push_back(d.level);
    partition.push_back(d.partition);
    nodes.push_back(d.nodes);
    theta.push_back(d.theta);
    split.push_back(d.split ? 1 : 0);
  }
  file.write(group + "/level", level);
  file.write(group + "/partition", partition);
  file.write(group + "/nodes", nodes);
  file.write(group + "/theta", theta);
  file.write(group + "/split", split);
}

/// The part of a run every file holds: its trace, best θ, hierarchy and metrics.
void write_run_body(h5::File& file, const std::string& group, const StudyRun& run) {
  const EstimatorReport& r = run.report;
  file.set_attribute(group, "case", run.case_id);
  file.set_attribute(group, "heart", run.heart);
  file.set_attribute(group, "method", run.method);
  file.set_attribute(group, "kind", run.kind);
  file.set_attribute(group, "segments", join(run.segments, ","));
  file.set_attribute(group, "options", run.options);
  file.set_attribute(group, "inputs", run.inputs);
  file.set_attribute(group, "finished", static_cast<std::int64_t>(run.finished ? 1 : 0));
  file.set_attribute(group, "stop_reason", r.stop_reason);
  file.set_attribute(group, "budget", static_cast<std::int64_t>(r.budget));
  file.set_attribute(group, "evaluations", static_cast<std::int64_t>(r.evaluations()));
  file.set_attribute(group, "seconds", run.seconds);
  file.set_attribute(group, "vae_reconstruction_dice", run.vae_reconstruction_dice);
  file.set_attribute(group, "vae_reconstruction_value", run.vae_reconstruction_value);
  file.set_attribute(group, "truth_value", run.truth_value);
  file.set_attribute(group, "healthy_value", run.healthy_value);
  file.set_attribute(group, "vae", run.vae);
  file.write(group + "/values", as_vector(r.values));
  file.set_attribute(group + "/values", "definition", std::string("f = -||Y_meas - Y(theta)||_F^2, mV^2"));
  file.write(group + "/stage", as_int64(r.stage));
  file.write(group + "/parameters", r.parameters);
  file.write(group + "/parameter_count", as_int64(r.parameter_count));
  if (!r.proposal_iteration.empty()) {
    file.write(group + "/proposal_iteration", as_int64(r.proposal_iteration));
    file.write(group + "/proposal_hyperparameters", r.proposal_hyperparameters);
  }
  file.write(group + "/truth_theta", as_vector(run.truth));
  if (r.best_index >= 0) {
    file.write(group + "/theta", as_vector(r.best_theta));
    file.set_attribute(group + "/theta", "best_index", static_cast<std::int64_t>(r.best_index));
    file.set_attribute(group + "/theta", "best_value", r.best_value);
  }
  if (!r.hierarchy.empty()) write_hierarchy(file, group + "/hierarchy", r.hierarchy);
  if (run.uncertainty) write_uncertainty_group(file, group + "/uncertainty", *run.uncertainty);
  if (run.metrics) {
    const EstimateMetrics& m = *run.metrics;
    file.set_attribute(group, "dice", m.dice);
    file.set_attribute(group, "rmse", m.rmse);
    file.set_attribute(group, "truth_infarct_fraction", m.truth_infarct_fraction);
    file.set_attribute(group, "estimate_infarct_fraction", m.estimate_infarct_fraction);
    file.set_attribute(group, "estimate_threshold", m.estimate_threshold);
  }
}

/// Whether @p run's reconstruction is the truth through the heart's default VAE read as the paper
/// reads it (the decoder's mean): every FS and FH run's, and a BO-VAE run's without another decoding.
bool reads_the_default_mean(const StudyRun& run) {
  return run.vae == "default" && run.options.find("theta_decoding=") == std::string::npos;
}

std::vector<int> parse_segments(const std::string& text) {
  std::vector<int> segments;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) segments.push_back(std::stoi(item));
  return segments;
}

}  // namespace

void write_study_run(const std::string& path, const StudyRun& run) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kStudyRunSchema, kStudySchemaVersion, "", 0);
    write_run_body(file, "/", run);
    file.close();
  }
  output.commit();
}

StudyRun read_study_run(const std::string& path) {
  const h5::File file = h5::File::open_read(path);
  h5::require_schema(file, kStudyRunSchema, kStudySchemaVersion);
  StudyRun run;
  run.case_id = file.attribute_string("/", "case");
  run.heart = file.attribute_string("/", "heart");
  run.method = file.attribute_string("/", "method");
  run.kind = file.attribute_string("/", "kind");
  run.segments = parse_segments(file.attribute_string("/", "segments"));
  run.options = file.attribute_string("/", "options");
  if (file.has_attribute("/", "inputs")) run.inputs = file.attribute_string("/", "inputs");
  run.finished = file.attribute_int("/", "finished") != 0;
  run.seconds = file.attribute_double("/", "seconds");
  run.vae_reconstruction_dice = file.attribute_double("/", "vae_reconstruction_dice");
  // Runs written before the misfits were recorded get them from the runner at its next start.
  if (file.has_attribute("/", "vae_reconstruction_value")) {
    run.vae_reconstruction_value = file.attribute_double("/", "vae_reconstruction_value");
  }
  if (file.has_attribute("/", "truth_value")) run.truth_value = file.attribute_double("/", "truth_value");
  if (file.has_attribute("/", "healthy_value")) run.healthy_value = file.attribute_double("/", "healthy_value");
  // Runs written before @vae was recorded measured it through the default VAE.
  if (file.has_attribute("/", "vae")) run.vae = file.attribute_string("/", "vae");
  EstimatorReport& r = run.report;
  r.method = run.kind;
  r.stop_reason = file.attribute_string("/", "stop_reason");
  r.budget = file.attribute_int("/", "budget");
  const long n = file.attribute_int("/", "evaluations");
  const std::vector<double> values = file.read_vector<double>("/values", n);
  r.values = Eigen::Map<const Eigen::VectorXd>(values.data(), n);
  for (std::int64_t s : file.read_vector<std::int64_t>("/stage", n)) r.stage.push_back(static_cast<long>(s));
  long total = 0;
  for (std::int64_t p : file.read_vector<std::int64_t>("/parameter_count", n)) {
    r.parameter_count.push_back(static_cast<long>(p));
    total += p;
  }
  r.parameters = file.read_vector<double>("/parameters", total);
  // Written by BO methods only (and not before resumed runs took their proposals from it).
  if (file.exists("/proposal_iteration")) {
    const auto iteration = file.read_vector<std::int64_t>("/proposal_iteration", -1);
    if (static_cast<long>(iteration.size()) > n) {
      throw FileError(path + ": /proposal_iteration: " + std::to_string(iteration.size()) + " entries for " +
                      std::to_string(n) + " evaluations");
    }
    long width = 0;
    for (size_t i = 0; i < iteration.size(); ++i) {
      r.proposal_iteration.push_back(static_cast<long>(iteration[i]));
      width += r.parameter_count[i] + 2;
    }
    r.proposal_hyperparameters = file.read_vector<double>("/proposal_hyperparameters", width);
  }
  const std::vector<double> truth = file.read_vector<double>("/truth_theta", -1);
  run.truth = Eigen::Map<const Eigen::VectorXd>(truth.data(), static_cast<long>(truth.size()));
  if (file.exists("/theta")) {
    const std::vector<double> best = file.read_vector<double>("/theta", run.truth.size());
    r.best_theta = Eigen::Map<const Eigen::VectorXd>(best.data(), static_cast<long>(best.size()));
    r.best_index = file.attribute_int("/theta", "best_index");
    r.best_value = file.attribute_double("/theta", "best_value");
  }
  if (file.exists("/hierarchy")) {
    const auto level = file.read_vector<std::int64_t>("/hierarchy/level", -1);
    const long rows = static_cast<long>(level.size());
    const auto partition = file.read_vector<std::int64_t>("/hierarchy/partition", rows);
    const auto nodes = file.read_vector<std::int64_t>("/hierarchy/nodes", rows);
    const auto theta = file.read_vector<double>("/hierarchy/theta", rows);
    const auto split = file.read_vector<std::int64_t>("/hierarchy/split", rows);
    for (size_t i = 0; i < level.size(); ++i) {
      r.hierarchy.push_back({static_cast<long>(level[i]), static_cast<long>(partition[i]), static_cast<long>(nodes[i]),
                             theta[i], split[i] != 0});
    }
  }
  if (file.exists("/uncertainty")) run.uncertainty = read_uncertainty_group(file, "/uncertainty", run.truth.size());
  if (file.has_attribute("/", "dice")) {
    EstimateMetrics m;
    m.dice = file.attribute_double("/", "dice");
    m.rmse = file.attribute_double("/", "rmse");
    m.truth_infarct_fraction = file.attribute_double("/", "truth_infarct_fraction");
    m.estimate_infarct_fraction = file.attribute_double("/", "estimate_infarct_fraction");
    m.estimate_threshold = file.attribute_double("/", "estimate_threshold");
    run.metrics = m;
  }
  return run;
}

void write_study_results(const std::string& path, const StudyConfig& study,
                         const std::vector<StudyHeartGeometry>& hearts, const std::vector<StudyRun>& runs) {
  AtomicOutput output(path);
  {
    h5::File file = h5::File::create(output.temporary_path());
    file.set_display_name(path);
    h5::write_meta(file, kExperimentSchema, kStudySchemaVersion, "", study.seed);
    file.set_attribute("/", "study", study.name);
    file.set_attribute("/", "reference_method", study.reference_method);
    file.set_attribute("/", "snr_db", study.snr_db);
    file.create_group("/hearts");
    for (const StudyHeartGeometry& heart : hearts) {
      const std::string group = "/hearts/" + heart.name;
      file.create_group(group);
      file.write_matrix(group + "/nodes", heart.heart->nodes);
      file.write(group + "/segment", std::vector<std::int64_t>(heart.heart->segment.begin(), heart.heart->segment.end()));
    }
    file.create_group("/cases");
    std::set<std::string> cases;
    std::map<std::string, double> default_reconstruction;  // case → through the default VAE
    for (const StudyRun& run : runs) {
      if (reads_the_default_mean(run)) default_reconstruction.emplace(run.case_id, run.vae_reconstruction_dice);
    }
    for (const StudyRun& run : runs) {
      const std::string case_group = "/cases/" + run.case_id;
      if (cases.insert(run.case_id).second) {
        file.create_group(case_group);
        file.set_attribute(case_group, "heart", run.heart);
        file.set_attribute(case_group, "segments", join(run.segments, ","));
        const auto found = default_reconstruction.find(run.case_id);
        file.set_attribute(case_group, "vae_reconstruction_dice",
                           found != default_reconstruction.end() ? found->second : std::numeric_limits<double>::quiet_NaN());
        file.write(case_group + "/truth_theta", as_vector(run.truth));
        file.create_group(case_group + "/methods");
      }
      const std::string group = case_group + "/methods/" + run.method;
      file.create_group(group);
      write_run_body(file, group, run);
    }
    file.close();
  }
  output.commit();
}

void write_study_csv(const std::string& path, const std::vector<StudyRun>& runs) {
  AtomicOutput output(path);
  {
    std::ofstream csv(output.temporary_path());
    csv.precision(8);
    csv << "case,heart,segments,method,kind,evaluations,budget,dice,rmse,truth_infarct_fraction,"
           "estimate_infarct_fraction,vae_reconstruction_dice,best_value,vae_reconstruction_value,truth_value,"
           "healthy_value,seconds,stop_reason\n";
    for (const StudyRun& run : runs) {
      // An unfinished run has no metrics: NaN, never a Dice of 0 that reads like a result.
      EstimateMetrics m = run.metrics.value_or(EstimateMetrics{});
      if (!run.metrics) m.dice = m.rmse = m.truth_infarct_fraction = m.estimate_infarct_fraction = NAN;
      csv << run.case_id << ',' << run.heart << ',' << join(run.segments, " ") << ',' << run.method << ',' << run.kind
          << ',' << run.report.evaluations() << ',' << run.report.budget << ',' << m.dice << ',' << m.rmse << ','
          << m.truth_infarct_fraction << ',' << m.estimate_infarct_fraction << ',' << run.vae_reconstruction_dice << ','
          << run.report.best_value << ',' << run.vae_reconstruction_value << ',' << run.truth_value << ','
          << run.healthy_value << ',' << run.seconds << ',' << run.report.stop_reason << '\n';
    }
    csv.flush();
    if (!csv) throw FileError(path + ": cannot write");
  }
  output.commit();
}

StudyRunFolder::StudyRunFolder(std::string folder) : folder_(std::move(folder)) {}

std::string StudyRunFolder::where(const std::string& case_id, const std::string& method, bool checkpoint) const {
  return (std::filesystem::path(folder_) / "runs" / case_id / (method + (checkpoint ? ".checkpoint.h5" : ".h5")))
      .string();
}

std::optional<StudyRun> StudyRunFolder::finished(const std::string& case_id, const std::string& method) {
  const std::string path = where(case_id, method, false);
  if (!std::filesystem::exists(path)) return std::nullopt;
  return read_study_run(path);
}

std::optional<StudyRun> StudyRunFolder::checkpoint(const std::string& case_id, const std::string& method) {
  const std::string path = where(case_id, method, true);
  if (!std::filesystem::exists(path)) return std::nullopt;
  return read_study_run(path);
}

void StudyRunFolder::save_checkpoint(const StudyRun& run) {
  const std::string path = where(run.case_id, run.method, true);
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  write_study_run(path, run);
}

void StudyRunFolder::save_finished(const StudyRun& run) {
  const std::string path = where(run.case_id, run.method, false);
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  write_study_run(path, run);
  std::filesystem::remove(where(run.case_id, run.method, true));
}

namespace {

std::string format(double value, int digits = 3) {
  if (!std::isfinite(value)) return "–";
  std::ostringstream text;
  text.setf(std::ios::fixed);
  text.precision(digits);
  text << value;
  return text.str();
}

std::string p_value(double p) {
  if (!std::isfinite(p)) return "–";
  std::ostringstream text;
  text.precision(2);
  // Two decimals hold p ≥ 0.01; a smaller p keeps two significant digits (not "0.00").
  text << (p < 0.01 ? std::scientific : std::fixed) << p;
  return text.str();
}

/// Six significant digits: for a value of any magnitude (a temperature of 0.5 or 1000).
std::string general(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

std::string mean_sd(const SampleSummary& s, int digits) {
  return format(s.mean, digits) + " ± " + format(s.sd, digits) + " (median " + format(s.median, digits) + ")";
}

/// P(infarct) of every method: the Dice of the P ≥ ½ map, the Brier score and the reliability
/// table pooled over every case's nodes, with the verdict of issue 34's rule (each bin holding
/// ≥ 1 % of the nodes within 0.1 of its mean P). FS and FH score their point estimates. Below
/// each method with ≥ 2 cases, its P recalibrated leaving one case out (recalibration.hpp).
void write_uncertainty_section(std::ostream& md, const std::vector<std::string>& methods,
                               const std::vector<StudyRun>& runs) {
  bool any = false;
  for (const StudyRun& run : runs) any = any || (run.finished && run.uncertainty);
  if (!any) return;
  md << "\n## Uncertainty\n\n"
     << "P(infarct) per node: a latent search's from the posterior over z (docs/study.md, \"Uncertainty\"; T its "
        "likelihood's temperature), a point estimate's 1 at or above its Otsu threshold and 0 elsewhere. Brier: "
        "the mean of (P − 1[infarct])² over every case's nodes. Reliability: nodes pooled over the cases by their P, "
        "with the fraction truly infarcted (truth θ ≥ "
     << kTruthInfarctThreshold << "); calibrated when every bin holding ≥ 1 % of the nodes is within 0.1 of its "
        "mean P. *recalibrated*: each case's P through the isotonic map fitted on the study's other cases of the "
        "method (leave one case out; `cardiobo calibrate` fits one map on whole studies).\n\n"
     << "| method | cases | Dice of P ≥ 0.5 | Brier | calibrated | T | n_eff | bins: P range → nodes, fraction infarcted |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  const auto row = [&md](const std::string& label, const ProbabilityScore& score, const std::string& temperature,
                         const std::string& effective) {
    md << "| " << label << " | " << score.half_dice.size() << " | " << mean_sd(summarise_sample(score.half_dice), 3)
       << " | " << format(score.brier, 4) << " | " << reliability_verdict(score.reliability) << " | " << temperature
       << " | " << effective << " | " << reliability_bins(score.reliability) << " |\n";
  };
  for (const std::string& method : methods) {
    std::vector<double> effective, temperature;
    std::vector<Eigen::VectorXd> probability;
    std::vector<std::vector<bool>> truth;
    for (const StudyRun& run : runs) {
      if (run.method != method || !run.finished) continue;
      Eigen::VectorXd p = run_infarct_probability(run);
      if (p.size() == 0) continue;
      probability.push_back(std::move(p));
      truth.push_back(truth_infarct_mask(run.truth));
      if (run.uncertainty) {
        effective.push_back(run.uncertainty->effective_samples);
        temperature.push_back(run.uncertainty->temperature);
      }
    }
    if (probability.empty()) continue;
    const std::string t = temperature.empty() ? std::string("—") : general(summarise_sample(temperature).median);
    const std::string n_eff = effective.empty() ? std::string("—") : format(summarise_sample(effective).median, 0);
    row(method, score_infarct_probability(probability, truth), t, n_eff);
    if (probability.size() >= 2) {
      row(method + ", recalibrated", score_infarct_probability(leave_one_case_out_recalibration(probability, truth), truth),
          t, n_eff);
    }
  }
}

/// The cases whose infarct the ECG barely shows: the healthy heart fits within kFaintInfarct of the
/// truth's misfit (the noise's), so that no method can be sure of it (docs/study.md). Each
/// method's median Dice on them and on the others.
constexpr double kFaintInfarct = 0.1;
void write_faint_cases(std::ostream& md, const std::vector<std::string>& methods, const std::vector<StudyRun>& runs) {
  std::map<std::string, bool> faint;  // case → barely shown
  for (const StudyRun& run : runs) {
    if (!std::isfinite(run.healthy_value) || !std::isfinite(run.truth_value) || run.truth_value >= 0.0) continue;
    faint[run.case_id] = (run.truth_value - run.healthy_value) < kFaintInfarct * -run.truth_value;
  }
  std::vector<std::string> ids;
  for (const auto& [id, is_faint] : faint) {
    if (is_faint) ids.push_back(id);
  }
  if (ids.empty()) return;
  md << "\nInfarcts the ECG barely shows (the healthy heart's misfit within " << format(100.0 * kFaintInfarct, 0)
     << " % of the truth's): " << ids.size() << " of " << faint.size() << " cases (";
  for (size_t i = 0; i < ids.size(); ++i) md << (i ? ", " : "") << ids[i];
  md << "). Median Dice on them / on the others:";
  for (const std::string& method : methods) {
    std::vector<double> on, off;
    for (const StudyRun& run : runs) {
      if (run.method != method || !run.finished || !run.metrics || faint.count(run.case_id) == 0) continue;
      (faint.at(run.case_id) ? on : off).push_back(run.metrics->dice);
    }
    if (on.empty() && off.empty()) continue;
    md << " " << method << " " << (on.empty() ? std::string("–") : format(summarise_sample(on).median, 3)) << " / "
       << (off.empty() ? std::string("–") : format(summarise_sample(off).median, 3)) << ";";
  }
  md << "\n";
}

/// Which limit each run's answer met, from its best misfit against the truth's own and its VAE's
/// encoding of the truth (docs/study.md, "What limits each method").
void write_limits_section(std::ostream& md, const std::vector<std::string>& methods, const std::vector<StudyRun>& runs) {
  bool any = false;
  for (const StudyRun& run : runs) any = any || (run.finished && run.metrics && std::isfinite(run.truth_value));
  if (!any) return;
  md << "\n## What limits each method\n\n"
     << "Per run, its best misfit f against two of the case's: the truth's own on the model heart, and the "
        "truth's encode → decode through the run's VAE (BO-VAE only). **objective**: the best fits at least as "
        "well as the truth, so noise and the model's error let another map explain the ECG. **search**: the "
        "latent space holds a better fit (the encoding's) that the search did not find. **space**: neither — "
        "the method's parameters cannot reach the truth's fit. Each: runs, median Dice.\n\n"
     << "| method | cases | objective | search | space |\n|---|---|---|---|---|\n";
  const auto cell = [](const std::vector<double>& dice) {
    return dice.empty() ? std::string("0") : std::to_string(dice.size()) + ", " + format(summarise_sample(dice).median, 3);
  };
  for (const std::string& method : methods) {
    std::vector<double> objective, search, space;
    for (const StudyRun& run : runs) {
      if (run.method != method || !run.finished || !run.metrics || !std::isfinite(run.truth_value)) continue;
      const double best = run.report.best_value, dice = run.metrics->dice;
      if (best >= run.truth_value) {
        objective.push_back(dice);
      } else if (std::isfinite(run.vae_reconstruction_value) && run.kind == to_string(StudyMethodKind::BoVae) &&
                 best < run.vae_reconstruction_value) {
        search.push_back(dice);
      } else {
        space.push_back(dice);
      }
    }
    const size_t count = objective.size() + search.size() + space.size();
    if (count == 0) continue;
    md << "| " << method << " | " << count << " | " << cell(objective) << " | " << cell(search) << " | " << cell(space)
       << " |\n";
  }
  write_faint_cases(md, methods, runs);
}

}  // namespace

std::string reliability_verdict(const std::vector<ReliabilityBin>& table) {
  const ReliabilityBin* off = miscalibrated_bin(table);
  if (!off) return "yes";
  return "no: [" + format(off->low, 1) + ", " + format(off->high, 1) + "): " + format(off->fraction_infarcted(), 2) +
         " at P̄ " + format(off->mean_probability(), 2);
}

std::string reliability_bins(const std::vector<ReliabilityBin>& table) {
  std::string text;
  for (const ReliabilityBin& bin : table) {
    if (bin.nodes == 0) continue;
    if (!text.empty()) text += " ";
    text += "[" + format(bin.low, 1) + ", " + format(bin.high, 1) + "): " + std::to_string(bin.nodes) + ", " +
            format(bin.fraction_infarcted(), 2) + " (P̄ " + format(bin.mean_probability(), 2) + ");";
  }
  return text;
}

void write_study_summary(const std::string& path, const StudyConfig& study, const std::vector<StudyRun>& runs) {
  std::vector<std::string> methods;
  for (const StudyMethod& method : study.methods) methods.push_back(method.name);
  // case → method → run, finished runs only
  std::map<std::string, std::map<std::string, const StudyRun*>> table;
  std::set<std::string> cases;
  for (const StudyRun& run : runs) {
    cases.insert(run.case_id);
    if (run.finished && run.metrics) table[run.case_id][run.method] = &run;
  }
  AtomicOutput output(path);
  {
    std::ofstream md(output.temporary_path());
    md << "# Study " << study.name << "\n\n";
    md << cases.size() << " cases on " << study.hearts.size() << " heart(s), " << methods.size()
       << " methods, measured ECG at " << study.snr_db << " dB SNR. Dice: truth θ ≥ " << kTruthInfarctThreshold
       << " against the estimate ≥ its Otsu threshold. Figures: `tools/plot_study.py` (docs/study.md).\n\n";
    md << "| method | cases | Dice | RMSE | evaluations | seconds | truth through its VAE (Dice) |\n"
          "|---|---|---|---|---|---|---|\n";
    for (const std::string& method : methods) {
      std::vector<double> dice, rmse, evaluations, seconds, ceiling;
      for (const auto& [id, row] : table) {
        const auto found = row.find(method);
        if (found == row.end()) continue;
        if (found->second->kind == to_string(StudyMethodKind::BoVae) && std::isfinite(found->second->vae_reconstruction_dice)) {
          ceiling.push_back(found->second->vae_reconstruction_dice);
        }
        dice.push_back(found->second->metrics->dice);
        rmse.push_back(found->second->metrics->rmse);
        evaluations.push_back(static_cast<double>(found->second->report.evaluations()));
        seconds.push_back(found->second->seconds);
      }
      md << "| " << method << " | " << dice.size() << " | " << mean_sd(summarise_sample(dice), 3) << " | "
         << mean_sd(summarise_sample(rmse), 4) << " | " << mean_sd(summarise_sample(evaluations), 0) << " | "
         << mean_sd(summarise_sample(seconds), 1) << " | "
         << (ceiling.empty() ? std::string("—") : mean_sd(summarise_sample(ceiling), 3)) << " |\n";
    }
    std::vector<double> reconstruction;
    for (const auto& [id, row] : table) {
      for (const auto& [name, run] : row) {
        if (!reads_the_default_mean(*run) || !std::isfinite(run->vae_reconstruction_dice)) continue;
        reconstruction.push_back(run->vae_reconstruction_dice);
        break;
      }
    }
    if (!reconstruction.empty()) {
      md << "\nThe truth's own encode → decode through the default VAE: Dice "
         << mean_sd(summarise_sample(reconstruction), 3) << " over " << reconstruction.size()
         << " cases (the share of the error the VAE alone accounts for).\n";
    }
    md << "\n## Paired tests against " << study.reference_method << "\n\n"
       << "Two-sided, over the cases both methods finished; positive differences favour " << study.reference_method
       << " (higher Dice, lower RMSE).\n\n"
       << "| method | pairs | ΔDice mean | t-test p | Wilcoxon p | ΔRMSE mean | t-test p | Wilcoxon p |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    for (const std::string& method : methods) {
      if (method == study.reference_method) continue;
      std::vector<double> dice_ref, dice_other, rmse_ref, rmse_other;
      for (const auto& [id, row] : table) {
        const auto ref = row.find(study.reference_method), other = row.find(method);
        if (ref == row.end() || other == row.end()) continue;
        dice_ref.push_back(ref->second->metrics->dice);
        dice_other.push_back(other->second->metrics->dice);
        // RMSE: lower is better, so the reference's advantage is other − reference.
        rmse_ref.push_back(other->second->metrics->rmse);
        rmse_other.push_back(ref->second->metrics->rmse);
      }
      const PairedTest dice_t = paired_t_test(dice_ref, dice_other), dice_w = wilcoxon_signed_rank(dice_ref, dice_other);
      const PairedTest rmse_t = paired_t_test(rmse_ref, rmse_other), rmse_w = wilcoxon_signed_rank(rmse_ref, rmse_other);
      double dice_mean = 0.0, rmse_mean = 0.0;
      for (size_t i = 0; i < dice_ref.size(); ++i) {
        dice_mean += (dice_ref[i] - dice_other[i]) / static_cast<double>(dice_ref.size());
        rmse_mean += (rmse_ref[i] - rmse_other[i]) / static_cast<double>(dice_ref.size());
      }
      md << "| " << method << " | " << dice_ref.size() << " | " << format(dice_ref.empty() ? NAN : dice_mean) << " | "
         << p_value(dice_t.p_value) << " | " << p_value(dice_w.p_value) << " | "
         << format(dice_ref.empty() ? NAN : rmse_mean, 4) << " | " << p_value(rmse_t.p_value) << " | "
         << p_value(rmse_w.p_value) << " |\n";
    }
    write_limits_section(md, methods, runs);
    write_uncertainty_section(md, methods, runs);
    md << "\n## Figures\n\nAfter `tools/plot_study.py DIR`: the paper's Fig. 2 (Dice, RMSE and evaluations per method) "
          "and its Fig. 3 (θ maps of the truth and every method, FH's tree) for the first cases.\n\n"
       << "![Dice, RMSE and evaluations per method](study_metrics.png)\n";
    std::vector<std::string> drawn;  // the first two cases in study order, as plot_study.py draws them
    for (const StudyRun& run : runs) {
      if (drawn.size() < 2 && std::find(drawn.begin(), drawn.end(), run.case_id) == drawn.end()) drawn.push_back(run.case_id);
    }
    for (const std::string& id : drawn) md << "![θ maps of case " << id << "](study_theta_" << id << ".png)\n";
    md << "\nPer case: `results.csv`; estimates, traces and FH's tree: `results.h5`.\n";
    md.flush();
    if (!md) throw FileError(path + ": cannot write");
  }
  output.commit();
}

}  // namespace cardiobo
