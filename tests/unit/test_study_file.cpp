// The study's result files (study_file.hpp): what they say about the VAE behind each run.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/study_file.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;

StudyRun finished_run(const std::string& method, const std::string& kind, const std::string& vae, double reconstruction) {
  StudyRun run;
  run.case_id = "h-c1";
  run.heart = "h";
  run.method = method;
  run.kind = kind;
  run.segments = {7};
  run.options = "kind=" + kind;
  run.finished = true;
  run.truth = Eigen::VectorXd::Constant(4, 0.15);
  run.truth(0) = 0.5;
  run.report.method = kind;
  run.report.values = Eigen::VectorXd::Constant(1, -2.0);
  run.report.stage = {0};
  run.report.parameter_count = {1};
  run.report.parameters = {0.0};
  run.report.best_index = 0;
  run.report.best_theta = run.truth;
  run.metrics = EstimateMetrics{};
  run.metrics->dice = 1.0;
  run.vae = vae;
  run.vae_reconstruction_dice = reconstruction;
  return run;
}

TEST(StudyFiles, EachRunReportsTheTruthThroughItsOwnVae) {
  const fs::path dir = fs::path(testing::TempDir()) / "study_file_vae";
  fs::create_directories(dir);
  const std::vector<StudyRun> runs = {finished_run("bo-d5", "bo-vae", "d5", 0.9),
                                      finished_run("bo", "bo-vae", "default", 0.6),
                                      finished_run("fs", "fs", "default", 0.6)};
  StudyConfig study;
  study.name = "vae-ceiling";
  study.reference_method = "bo";
  for (const StudyRun& run : runs) {
    StudyMethod method;
    method.name = run.method;
    study.methods.push_back(method);
  }
  study.hearts.resize(1);

  const std::string run_file = (dir / "run.h5").string();
  write_study_run(run_file, runs[0]);
  const StudyRun back = read_study_run(run_file);
  EXPECT_EQ(back.vae, "d5");
  EXPECT_EQ(back.vae_reconstruction_dice, 0.9);

  Heart heart;
  heart.nodes = Points::Zero(4, 3);
  heart.segment = {7, 7, 8, 8};
  write_study_results((dir / "results.h5").string(), study, {{"h", &heart}}, runs);
  const h5::File results = h5::File::open_read((dir / "results.h5").string());
  // The case's own figure is the default VAE's, whichever run came first.
  EXPECT_EQ(results.attribute_double("/cases/h-c1", "vae_reconstruction_dice"), 0.6);
  EXPECT_EQ(results.attribute_double("/cases/h-c1/methods/bo-d5", "vae_reconstruction_dice"), 0.9);

  write_study_summary((dir / "summary.md").string(), study, runs);
  std::ifstream in(dir / "summary.md");
  std::stringstream text;
  text << in.rdbuf();
  const std::string summary = text.str();
  const auto row = [&](const std::string& method) {
    const size_t at = summary.find("| " + method + " | ");
    return at == std::string::npos ? std::string() : summary.substr(at, summary.find('\n', at) - at);
  };
  EXPECT_NE(row("bo-d5").find("| 0.900"), std::string::npos) << row("bo-d5");
  EXPECT_NE(row("bo").find("| 0.600"), std::string::npos) << row("bo");
  EXPECT_NE(row("fs").find("| — |"), std::string::npos) << row("fs");
  EXPECT_NE(summary.find("through the default VAE: Dice 0.600"), std::string::npos) << summary;
}

}  // namespace
}  // namespace cardiobo

namespace cardiobo {
namespace {

/// A run's best misfit against its case's two references: the truth's own misfit and that of the
/// truth's encoding through the run's VAE.
StudyRun run_with_misfits(const std::string& method, const std::string& kind, const std::string& case_id,
                          double best, double encoded, double truth, double dice) {
  StudyRun run = finished_run(method, kind, "default", 0.6);
  run.case_id = case_id;
  run.report.values = Eigen::VectorXd::Constant(1, best);
  run.report.best_value = best;
  run.vae_reconstruction_value = encoded;
  run.truth_value = truth;
  run.healthy_value = truth - 25.0;
  run.metrics->dice = dice;
  return run;
}

TEST(StudyFiles, TheSummaryNamesTheLimitEachRunMetFromItsMisfits) {
  const fs::path dir = fs::path(testing::TempDir()) / "study_file_limits";
  fs::create_directories(dir);
  // bo: one run fits as well as the truth (objective), one below its encoding (search), one
  // between (space); fs: above the truth, and below the encoding, which does not count for FS.
  const std::vector<StudyRun> runs = {run_with_misfits("bo", "bo-vae", "c1", -9.9, -12.0, -10.0, 0.1),
                                      run_with_misfits("bo", "bo-vae", "c2", -15.0, -11.0, -10.0, 0.2),
                                      run_with_misfits("bo", "bo-vae", "c3", -11.0, -14.0, -10.0, 0.7),
                                      run_with_misfits("fs", "fs", "c1", -10.0, -12.0, -10.0, 0.4),
                                      run_with_misfits("fs", "fs", "c2", -15.0, -11.0, -10.0, 0.5)};
  StudyConfig study;
  study.name = "limits";
  study.reference_method = "bo";
  for (const std::string name : {"bo", "fs"}) {
    StudyMethod method;
    method.name = name;
    study.methods.push_back(method);
  }
  study.hearts.resize(1);
  const std::string run_file = (dir / "run.h5").string();
  write_study_run(run_file, runs[1]);
  const StudyRun back = read_study_run(run_file);
  EXPECT_EQ(back.vae_reconstruction_value, -11.0);
  EXPECT_EQ(back.truth_value, -10.0);
  EXPECT_EQ(back.healthy_value, -35.0);

  write_study_summary((dir / "summary.md").string(), study, runs);
  std::ifstream in(dir / "summary.md");
  std::stringstream text;
  text << in.rdbuf();
  const std::string summary = text.str();
  const size_t section = summary.find("## What limits each method");
  ASSERT_NE(section, std::string::npos) << summary;
  EXPECT_NE(summary.find("| bo | 3 | 1, 0.100 | 1, 0.200 | 1, 0.700 |", section), std::string::npos) << summary;
  EXPECT_NE(summary.find("| fs | 2 | 1, 0.400 | 0 | 1, 0.500 |", section), std::string::npos) << summary;
  // Every case's infarct shows in the ECG (the healthy heart's misfit 25 above the truth's 10).
  EXPECT_EQ(summary.find("barely shows"), std::string::npos) << summary;

  // A fourth case whose healthy heart fits within 10 % of the truth: named, with the Dice there.
  std::vector<StudyRun> with_faint = runs;
  for (const std::string name : {"bo", "fs"}) {
    StudyRun faint = run_with_misfits(name, name == "bo" ? "bo-vae" : "fs", "c4", -10.4, -10.5, -10.0, 0.05);
    faint.healthy_value = -10.5;
    with_faint.push_back(faint);
  }
  write_study_summary((dir / "summary.md").string(), study, with_faint);
  std::ifstream again(dir / "summary.md");
  std::stringstream faint_text;
  faint_text << again.rdbuf();
  const std::string faint_summary = faint_text.str();
  EXPECT_NE(faint_summary.find("barely shows (the healthy heart's misfit within 10 % of the truth's): 1 of 4 cases (c4). "
                               "Median Dice on them / on the others: bo 0.050 / 0.200; fs 0.050 / 0.450;"),
            std::string::npos)
      << faint_summary;
}

TEST(StudyFiles, ARunKeepsItsProposalsBitForBitAndRefusesMoreThanItsEvaluations) {
  const fs::path dir = fs::path(testing::TempDir()) / "study_file_proposals";
  fs::create_directories(dir);
  StudyRun run = finished_run("bo", "bo-vae", "default", 0.6);
  run.report.values = Eigen::Vector2d(-2.0, -1.5);
  run.report.stage = {0, 1};
  run.report.parameter_count = {1, 1};
  run.report.parameters = {0.25, -0.75};
  run.report.proposal_iteration = {0, 1};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  run.report.proposal_hyperparameters = {nan, nan, nan, 0.1, -0.3, -13.815510557964274};
  const std::string path = (dir / "run.h5").string();
  write_study_run(path, run);
  const StudyRun back = read_study_run(path);
  EXPECT_EQ(back.report.proposal_iteration, run.report.proposal_iteration);
  ASSERT_EQ(back.report.proposal_hyperparameters.size(), 6u);
  EXPECT_TRUE(std::isnan(back.report.proposal_hyperparameters[0]));
  EXPECT_EQ(back.report.proposal_hyperparameters[5], run.report.proposal_hyperparameters[5]);

  run.report.proposal_iteration = {0, 1, 2};
  write_study_run(path, run);
  test::expect_error<FileError>([&] { read_study_run(path); }, {"/proposal_iteration", "3 entries for 2 evaluations"});
}

}  // namespace
}  // namespace cardiobo

namespace cardiobo {
namespace {

TEST(StudyMethodOptions, TheRefinementsBasisIsNamedOnlyWhenItIsNotTheSegments) {
  // Runs refined by segment before bumps existed keep matching their method's text.
  StudyMethod method;
  method.kind = StudyMethodKind::BoVae;
  method.refine_budget = 50;
  const std::string by_segment = study_method_options(method);
  EXPECT_NE(by_segment.find(" refine=50 refine_optimiser=nlopt-bobyqa"), std::string::npos) << by_segment;
  EXPECT_EQ(by_segment.find("refine_basis"), std::string::npos) << by_segment;
  method.refine_bumps = 24;
  EXPECT_EQ(study_method_options(method), by_segment + " refine_basis=bumps refine_bumps=24");
}

TEST(StudyMethodKinds, EachNameParsesBackToItsKindAndNoOtherTextDoes) {
  const std::vector<std::string> names = study_method_kind_names();
  ASSERT_EQ(names, (std::vector<std::string>{"bo-vae", "fs", "fh"}));
  for (const std::string& name : names) {
    const std::optional<StudyMethodKind> kind = parse_study_method_kind(name);
    ASSERT_TRUE(kind.has_value()) << name;
    EXPECT_EQ(to_string(*kind), name);
  }
  EXPECT_FALSE(parse_study_method_kind("FS").has_value());
  EXPECT_FALSE(parse_study_method_kind("").has_value());
}

}  // namespace
}  // namespace cardiobo
