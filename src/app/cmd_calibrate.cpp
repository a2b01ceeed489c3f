// cardiobo calibrate: fits the isotonic recalibration map of one study method's P(infarct) on the
// finished runs of whole studies (recalibration.hpp), writes it for `estimate --calibration`, and
// scores P raw and recalibrated on the studies it was fitted on and on held-out ones.
// docs/study.md ("Uncertainty") describes the command.

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>
#include <cmath>
#include <iostream>
#include <limits>

#include "app/app.hpp"
#include "cardiobo/inference/latent_posterior.hpp"
#include "cardiobo/inference/recalibration.hpp"
#include "cardiobo/io/recalibration_file.hpp"
#include "cardiobo/io/study_file.hpp"
#include "cardiobo/study/stats.hpp"
#include "cardiobo/support/error.hpp"

namespace cardiobo::app {

namespace {

namespace fs = std::filesystem;

struct CalibrateOptions {
  std::vector<std::string> studies, tests;
  std::string method, output;
};

/// One method's finished runs of a set of studies, as P and truth per case.
struct MethodCases {
  std::vector<Eigen::VectorXd> probability;
  std::vector<std::vector<bool>> infarcted;
  std::vector<std::string> files;  ///< the run files read
  std::string options;             ///< the method's options as its runs recorded them
  double temperature = std::numeric_limits<double>::quiet_NaN();  ///< of their posteriors
  std::string first_run;
};

/// Every finished run of @p method in the study folders @p studies; their options, and the
/// temperature of their posteriors, must agree with @p cases' (the first run's when empty).
MethodCases read_method_cases(const std::vector<std::string>& studies, const std::string& method, MethodCases cases = {}) {
  for (const std::string& study : studies) {
    const fs::path runs = fs::path(study) / "runs";
    if (!fs::is_directory(runs)) {
      throw FileError(runs.string() + ": no runs (not a study folder of `cardiobo experiment`)");
    }
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(runs)) {
      const fs::path run = entry.path() / (method + ".h5");
      if (entry.is_directory() && fs::exists(run)) files.push_back(run);
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw InputError(runs.string() + ": no finished run of method " + method);
    for (const fs::path& file : files) {
      const StudyRun run = read_study_run(file.string());
      const double temperature = run.uncertainty ? run.uncertainty->temperature : std::nan("");
      if (cases.first_run.empty()) {
        cases.first_run = file.string();
        cases.options = run.options;
        cases.temperature = temperature;
      } else if (run.options != cases.options) {
        throw InputError(file.string() + ": @options: \"" + run.options + "\" differ from \"" + cases.options +
                         "\" of " + cases.first_run + " (a map belongs to one method as it ran)");
      } else if (run.uncertainty && temperature != cases.temperature) {
        throw InputError(file.string() + ": /uncertainty@temperature: " + fmt::format("{}", temperature) +
                         ", not the " + fmt::format("{}", cases.temperature) + " of " + cases.first_run);
      }
      Eigen::VectorXd p = run_infarct_probability(run);
      if (p.size() == 0) {
        throw InputError(file.string() + (run.kind == to_string(StudyMethodKind::BoVae)
                                              ? ": /uncertainty: missing (the study stopped before its posterior)"
                                              : ": no estimate to read P(infarct) from"));
      }
      cases.files.push_back(file.string());
      cases.probability.push_back(std::move(p));
      cases.infarcted.push_back(truth_infarct_mask(run.truth));
    }
  }
  return cases;
}

void print_row(const std::string& label, const ProbabilityScore& score) {
  const SampleSummary dice = summarise_sample(score.half_dice);
  std::cout << "| " << label << " | " << score.half_dice.size() << " | " << fmt::format("{:.3f}", dice.median) << " | "
            << fmt::format("{:.4f}", score.brier) << " | " << reliability_verdict(score.reliability) << " | "
            << reliability_bins(score.reliability) << " |\n";
}

int run_calibrate(const CalibrateOptions& options) {
  for (const std::string& test : options.tests) {
    for (const std::string& study : options.studies) {
      if (fs::equivalent(test, study)) {
        throw InputError("--test " + test + ": is " + study + ", a study the map is fitted on (held out means not)");
      }
    }
  }
  const MethodCases fitted = read_method_cases(options.studies, options.method);
  refuse_outputs_over_inputs({options.output}, fitted.files);
  std::vector<double> p;
  std::vector<bool> truth;
  for (size_t k = 0; k < fitted.probability.size(); ++k) {
    p.insert(p.end(), fitted.probability[k].data(), fitted.probability[k].data() + fitted.probability[k].size());
    truth.insert(truth.end(), fitted.infarcted[k].begin(), fitted.infarcted[k].end());
  }
  RecalibrationFile file;
  file.map = fit_isotonic_recalibration(p, truth);
  file.method = options.method;
  file.method_options = fitted.options;
  file.studies = options.studies;
  file.temperature = fitted.temperature;
  file.cases = static_cast<long>(fitted.probability.size());
  file.nodes = static_cast<long>(p.size());

  std::vector<Eigen::VectorXd> in_sample;
  for (const Eigen::VectorXd& case_p : fitted.probability) in_sample.push_back(file.map.apply(case_p));
  std::cout << "| " << options.method << " | cases | median Dice of P ≥ 0.5 | Brier | calibrated | "
            << "bins: P range → nodes, fraction infarcted |\n|---|---|---|---|---|---|\n";
  print_row("fitted on, raw", score_infarct_probability(fitted.probability, fitted.infarcted));
  print_row("fitted on, recalibrated (in sample)", score_infarct_probability(in_sample, fitted.infarcted));
  if (fitted.probability.size() >= 2) {
    print_row("fitted on, recalibrated (leave one case out)",
              score_infarct_probability(leave_one_case_out_recalibration(fitted.probability, fitted.infarcted),
                                        fitted.infarcted));
  }
  if (!options.tests.empty()) {
    MethodCases held_out;
    held_out.first_run = fitted.first_run;
    held_out.options = fitted.options;
    held_out.temperature = fitted.temperature;
    held_out = read_method_cases(options.tests, options.method, std::move(held_out));
    std::vector<Eigen::VectorXd> recalibrated;
    for (const Eigen::VectorXd& case_p : held_out.probability) recalibrated.push_back(file.map.apply(case_p));
    print_row("held out, raw", score_infarct_probability(held_out.probability, held_out.infarcted));
    print_row("held out, recalibrated", score_infarct_probability(recalibrated, held_out.infarcted));
  }
  write_recalibration(options.output, file);
  spdlog::info("calibrate: {} on {} case(s) of {} study folder(s), {} nodes: {} knot(s); wrote {}", options.method,
               file.cases, options.studies.size(), file.nodes, file.map.probability.size(), options.output);
  return 0;
}

}  // namespace

Runner register_calibrate(CLI::App& app) {
  auto options = std::make_shared<CalibrateOptions>();
  CLI::App* command = app.add_subcommand(
      "calibrate",
      "Fit the recalibration map of one method's P(infarct) on finished studies (for estimate --calibration)");
  command->add_option("studies", options->studies,
                      "Study folders of `cardiobo experiment` whose runs the map is fitted on")
      ->required()
      ->check(CLI::ExistingDirectory);
  command->add_option("--method", options->method, "The study method whose P(infarct) is mapped, e.g. bo-ei-post1")
      ->required();
  command->add_option("-o,--output", options->output, "Recalibration file to write (HDF5), e.g. calibration.h5")
      ->required();
  command->add_option("--test", options->tests, "Held-out study folders to score the map on (not fitted on)")
      ->check(CLI::ExistingDirectory);
  command->footer("Prints, as a Markdown table, P(infarct)'s Brier score and reliability raw and recalibrated: in\n"
                  "sample, leaving one case out, and on the --test studies. docs/study.md, \"Uncertainty\".");
  return [options](const Device&) { return run_calibrate(*options); };
}

}  // namespace cardiobo::app
