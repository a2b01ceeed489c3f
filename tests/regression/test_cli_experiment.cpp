// `cardiobo experiment` end to end on configs/experiments/ci.yaml (docs/study.md): every output, a
// killed study resumed, the ensemble across estimations against one field per run, and bad input.

#include <gtest/gtest.h>

#include <cmath>

#include <map>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/recalibration_file.hpp"
#include "cardiobo/io/study_file.hpp"
#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;
using test::expect_clean_failure;
using test::run_cardiobo;
using test::csv_without_seconds;
using test::file_bytes;
using test::study_folder;

constexpr long kCases = 2, kMethods = 6;

class CliExperiment : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto& in = test::estimate_inputs();
    ASSERT_TRUE(in.ok) << in.log;
  }
};

TEST_F(CliExperiment, CiStudyWritesEveryOutputAndAKilledStudyResumesToTheSameCsv) {
  const std::string folder = study_folder();
  const std::string out = folder + "/out";
  const auto run = run_cardiobo("experiment " + folder + "/ci.yaml -o " + out);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const std::string csv = csv_without_seconds(out + "/results.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + kCases * kMethods) << csv;
  for (const char* method : {"bo-ei,", "bo-ei-iso,", "bo-ei-post1,", "bo-ei-postK,", "fs,", "fh,"}) {
    EXPECT_NE(csv.find(method), std::string::npos) << method;
  }
  // Every run carries the misfits of the truth and of its encoding (through the default VAE read as
  // its mean: the same for every method of a case).
  {
    std::istringstream rows(file_bytes(out + "/results.csv"));
    std::string line, cell;
    std::getline(rows, line);
    std::vector<std::string> header;
    for (std::istringstream cells(line); std::getline(cells, cell, ',');) header.push_back(cell);
    const auto column = [&](const std::string& name) {
      return static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
    };
    const size_t encoded = column("vae_reconstruction_value"), truth = column("truth_value"), id = column("case");
    const size_t healthy = column("healthy_value");
    ASSERT_LT(encoded, header.size());
    ASSERT_LT(truth, header.size());
    ASSERT_LT(healthy, header.size());
    std::map<std::string, std::string> encoded_by_case;
    while (std::getline(rows, line)) {
      std::vector<std::string> cells;
      for (std::istringstream in(line); std::getline(in, cell, ',');) cells.push_back(cell);
      const double e = std::stod(cells[encoded]), t = std::stod(cells[truth]);
      EXPECT_TRUE(std::isfinite(e) && std::isfinite(t) && e < 0.0 && t < 0.0) << line;
      EXPECT_LT(std::stod(cells[healthy]), t) << "the planted infarct shows in the ECG: " << line;
      const auto kept = encoded_by_case.emplace(cells[id], cells[encoded]).first;
      EXPECT_EQ(kept->second, cells[encoded]) << line;
    }
    EXPECT_EQ(encoded_by_case.size(), static_cast<size_t>(kCases));
  }
  const std::string summary = file_bytes(out + "/summary.md");
  EXPECT_NE(summary.find("| fs | 2 |"), std::string::npos) << summary;
  EXPECT_NE(summary.find("Paired tests against bo-ei-post1"), std::string::npos) << summary;
  const h5::File results = h5::File::open_read(out + "/results.h5");
  EXPECT_EQ(results.attribute_string("/meta", "schema"), kExperimentSchema);
  EXPECT_TRUE(results.exists("/cases/small-lateral/methods/fh/hierarchy/split"));
  // Every BO-VAE run carries its P(infarct), a probability per node; the baselines have none.
  const std::string probability = "/cases/small-lateral/methods/bo-ei-post1/uncertainty/infarct_probability";
  ASSERT_TRUE(results.exists(probability));
  const std::vector<double> p = results.read_vector<double>(probability, -1);
  EXPECT_EQ(p.size(), results.read_vector<double>("/cases/small-lateral/truth_theta", -1).size());
  EXPECT_TRUE(std::all_of(p.begin(), p.end(), [](double v) { return v >= 0.0 && v <= 1.0; }));
  EXPECT_FALSE(results.exists("/cases/small-lateral/methods/fs/uncertainty"));
  EXPECT_NE(summary.find("## Uncertainty"), std::string::npos) << summary;
  // FS is scored too, its point estimate read as a certain P(infarct).
  EXPECT_NE(summary.find("| fs | 2 |", summary.find("## Uncertainty")), std::string::npos) << summary;
  // Below each method, its P recalibrated leaving one case out.
  EXPECT_NE(summary.find("| bo-ei-post1, recalibrated | 2 |"), std::string::npos) << summary;
  // `cardiobo calibrate`: the map of one method's P fitted on the study's two runs of it, scored on
  // the study again as if held out; a method the study does not have fails in one line.
  // A copy of the study stands in for a held-out one (the same study itself is refused as --test).
  const std::string copy = folder + "/copy";
  fs::create_directories(copy);
  fs::copy(out + "/runs", copy + "/runs", fs::copy_options::recursive);
  const auto calibrate =
      run_cardiobo("calibrate " + out + " --method bo-ei-post1 -o " + folder + "/calibration.h5 --test " + copy);
  ASSERT_EQ(calibrate.exit_code, 0) << calibrate.output;
  EXPECT_NE(calibrate.output.find("| held out, recalibrated | 2 |"), std::string::npos) << calibrate.output;
  const RecalibrationFile map = read_recalibration(folder + "/calibration.h5");
  EXPECT_EQ(map.method, "bo-ei-post1");
  EXPECT_EQ(map.cases, 2);
  EXPECT_EQ(map.nodes, 2 * static_cast<long>(p.size()));
  EXPECT_EQ(map.method_options, read_study_run(out + "/runs/small-lateral/bo-ei-post1.h5").options);
  expect_clean_failure("calibrate " + out + " --method nope -o " + folder + "/nope.h5",
                       {"no finished run of method nope"}, folder + "/nope.h5");
  expect_clean_failure("calibrate " + out + " --method bo-ei-post1 -o " + folder + "/nope.h5 --test " + out,
                       {"--test", "held out"}, folder + "/nope.h5");
  expect_clean_failure("calibrate " + folder + " --method bo-ei-post1 -o " + folder + "/nope.h5",
                       {folder + "/runs", "no runs"}, folder + "/nope.h5");
  expect_clean_failure("calibrate " + out + " --method bo-ei-post1 -o " + out + "/runs/small-lateral/bo-ei-post1.h5",
                       {"bo-ei-post1.h5", "input"});
  {
    StudyRun other = read_study_run(copy + "/runs/small-lateral/bo-ei-post1.h5");
    other.options += " budget=21";
    write_study_run(copy + "/runs/small-lateral/bo-ei-post1.h5", other);
  }
  expect_clean_failure("calibrate " + out + " " + copy + " --method bo-ei-post1 -o " + folder + "/nope.h5",
                       {copy + "/runs/small-lateral/bo-ei-post1.h5", "@options"}, folder + "/nope.h5");

  // A killed study: one run finished (kept), one half done (a checkpoint), the rest never started.
  const std::string fs_run = out + "/runs/small-lateral/fs.h5";
  const std::string kept = out + "/runs/small-lateral/bo-ei.h5";
  const auto kept_time = fs::last_write_time(kept);
  StudyRun half = read_study_run(fs_run);
  const long done = half.report.evaluations() / 2;
  long parameters = 0;
  for (long i = 0; i < done; ++i) parameters += half.report.parameter_count[static_cast<size_t>(i)];
  half.report.values.conservativeResize(done);
  half.report.stage.resize(static_cast<size_t>(done));
  half.report.parameter_count.resize(static_cast<size_t>(done));
  half.report.parameters.resize(static_cast<size_t>(parameters));
  half.finished = false;
  half.metrics.reset();
  write_study_run(out + "/runs/small-lateral/fs.checkpoint.h5", half);
  fs::remove(fs_run);
  for (const auto& entry : fs::directory_iterator(out + "/runs")) {
    if (entry.path().filename() != "small-lateral") fs::remove_all(entry.path());
  }
  for (const char* method : {"bo-ei-iso", "bo-ei-post1", "bo-ei-postK", "fh"}) {
    fs::remove(out + "/runs/small-lateral/" + std::string(method) + ".h5");
  }
  fs::remove(out + "/results.csv");
  // Where the killed study stands: the one finished run, nothing simulated, no heart read.
  const auto standing = run_cardiobo("experiment " + folder + "/ci.yaml -o " + out + " --summarize");
  ASSERT_EQ(standing.exit_code, 0) << standing.output;
  EXPECT_NE(standing.output.find("1 finished runs in 1 case folders (1 checkpointed, unfinished)"), std::string::npos)
      << standing.output;
  const std::string partial = file_bytes(out + "/results.csv");
  EXPECT_EQ(std::count(partial.begin(), partial.end(), '\n'), 2) << partial;
  EXPECT_NE(partial.find(",bo-ei,"), std::string::npos) << partial;
  const auto resumed = run_cardiobo("experiment " + folder + "/ci.yaml -o " + out);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("1 resumed from checkpoints"), std::string::npos) << resumed.output;
  EXPECT_NE(resumed.output.find("1 finished earlier"), std::string::npos) << resumed.output;
  EXPECT_EQ(fs::last_write_time(kept), kept_time) << "a finished run was redone";
  EXPECT_FALSE(fs::exists(out + "/runs/small-lateral/fs.checkpoint.h5"));
  EXPECT_EQ(csv_without_seconds(out + "/results.csv"), csv);

  // The study file with one text replaced, written beside it as @p name.
  const auto write_changed = [&](const std::string& from, const std::string& to, const std::string& name) {
    std::string text = file_bytes(folder + "/ci.yaml");
    const size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    std::ofstream(folder + "/" + name) << text;
  };
  // A method changed under its old name is not passed off as the runs kept from before.
  write_changed("kind: fs, budget: 50", "kind: fs, budget: 60", "changed.yaml");
  test::expect_clean_failure("experiment " + folder + "/changed.yaml -o " + out,
                             {"runs/small-lateral/fs.h5", "@options", "budget=50", "budget=60"});

  // Nor are runs kept from other inputs (here the noise level: every measured ECG differs), as when a
  // study is continued on a machine that rebuilt its inputs differently.
  const StudyRun recorded = read_study_run(kept);
  EXPECT_EQ(recorded.inputs.rfind("measured=0x", 0), 0u) << recorded.inputs;
  EXPECT_NE(recorded.inputs.find(" vae=0x"), std::string::npos) << recorded.inputs;
  write_changed("snr_db: 20", "snr_db: 30", "noisier.yaml");
  test::expect_clean_failure("experiment " + folder + "/noisier.yaml -o " + out,
                             {"runs/small-lateral/", "@inputs", recorded.inputs, "delete the run"});
}

TEST_F(CliExperiment, EnsembleAcrossEstimationsGivesTheResultsOfOneFieldPerRun) {
  // One case: three estimations of three kinds side by side are what is compared.
  std::string yaml = test::kQuickStudy;
  const size_t generated = yaml.find("  generate:");
  ASSERT_NE(generated, std::string::npos);
  yaml.erase(generated, yaml.find('\n', generated) + 1 - generated);
  const std::string folder = study_folder(yaml);
  const auto together = run_cardiobo("experiment " + folder + "/ci.yaml -o " + folder + "/together");
  ASSERT_EQ(together.exit_code, 0) << together.output;
  const auto alone = run_cardiobo("experiment " + folder + "/ci.yaml --max-fields-per-run 1 -o " + folder + "/alone");
  ASSERT_EQ(alone.exit_code, 0) << alone.output;
  const std::string csv = csv_without_seconds(folder + "/together/results.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 4) << csv;
  EXPECT_EQ(csv_without_seconds(folder + "/alone/results.csv"), csv);
}

TEST_F(CliExperiment, ABumpRefinementFollowsTheSameSearchAndLeavesItsPosteriorAlone) {
  // Two bumps on a d = 2 VAE: the refinement's points have as many parameters as the latent ones,
  // so only the latent budget can tell them apart for the posterior.
  std::string yaml = test::kQuickStudy;
  const size_t methods = yaml.find("methods:\n");
  ASSERT_NE(methods, std::string::npos);
  yaml = yaml.substr(0, methods) +
         "methods:\n"
         "  - {name: bo, kind: bo-vae, acquisition: ei-post1, budget: 12}\n"
         "  - {name: bo-bumps, kind: bo-vae, acquisition: ei-post1, budget: 12, refine: 6, refine_basis: bumps, "
         "refine_bumps: 2}\n";
  yaml.replace(yaml.find("reference: bo-ei-post1"), std::string("reference: bo-ei-post1").size(), "reference: bo");
  const size_t generated = yaml.find("  generate:");
  yaml.erase(generated, yaml.find('\n', generated) + 1 - generated);
  const std::string folder = study_folder(yaml);
  const auto run = run_cardiobo("experiment " + folder + "/ci.yaml -o " + folder + "/out");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const StudyRun plain = read_study_run(folder + "/out/runs/small-lateral/bo.h5");
  const StudyRun bumps = read_study_run(folder + "/out/runs/small-lateral/bo-bumps.h5");
  ASSERT_EQ(bumps.report.evaluations(), 18);
  EXPECT_EQ(bumps.report.values.head(12), plain.report.values);
  for (long i = 12; i < 18; ++i) EXPECT_EQ(bumps.report.parameter_count[static_cast<size_t>(i)], 2);
  EXPECT_NE(bumps.options.find(" refine_basis=bumps refine_bumps=2"), std::string::npos) << bumps.options;
  ASSERT_TRUE(plain.uncertainty && bumps.uncertainty);
  EXPECT_EQ(bumps.uncertainty->infarct_probability, plain.uncertainty->infarct_probability)
      << "the refinement's points went into the posterior";
}

TEST_F(CliExperiment, RefusesABadStudyWithOneLineBeforeAnySimulation) {
  const std::string base = file_bytes(test::source_path("configs/experiments/ci.yaml"));
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string text = base;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  };
  struct Case {
    std::string yaml;
    std::vector<std::string> fragments;
  };
  const std::vector<Case> cases = {
      {replaced("kind: fs,", "kind: fsx,"), {"ci.yaml", "methods[4].kind", "fsx"}},
      {replaced("snr_db: 20", "snr_db: 20\ncolour: red"), {"ci.yaml", "colour"}},
      {replaced("{id: small-lateral, heart: small,", "{id: small-lateral, heart: big,"), {"ci.yaml", "cases.list[0].heart", "big"}},
      {replaced("segments: [5, 6, 11, 12]", "segments: [5, 19]"), {"ci.yaml", "cases.list[0].segments"}},
      {replaced("vae: small_vae.h5", "vae: other_vae.h5"), {"other_vae.h5", "another heart"}},
      {replaced("{id: small-lateral,", "{id: small-g1,"), {"ci.yaml", "small-g1", "appears twice"}},
      {replaced("segments: [5, 6, 11, 12]", "segments: [5, 6, 11, 12], theta: scar.h5"),
       {"ci.yaml", "cases.list[0].theta", "one of segments, theta or territory"}},
      {replaced("segments: [5, 6, 11, 12]", "theta: absent_scar.h5"), {"absent_scar.h5"}},
      {replaced("  generate: {", "  blobs: {per_heart: 2, compactness: 1.5}\n  generate: {"),
       {"ci.yaml", "cases.blobs.compactness", "1.5"}},
      {replaced("segments: [5, 6, 11, 12]", "territory: {artery: lmca}"), {"ci.yaml", "territory.artery", "lmca"}},
      {replaced("segments: [5, 6, 11, 12]", "segments: [5], territory: {artery: lad}"),
       {"ci.yaml", "cases.list[0].territory", "one of"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, refine: 10}"),
       {"ci.yaml", "methods[0].refine", "37"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, refine: 16, refine_basis: bumps, refine_bumps: 8}"),
       {"ci.yaml", "methods[0].refine", "17"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, refine: 40, refine_bumps: 8}"),
       {"ci.yaml", "methods[0].refine_bumps", "refine_basis: bumps"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, refine_basis: bumps}"),
       {"ci.yaml", "methods[0].refine_basis", "refine: R"}},
      {replaced("acquisition: ei, budget: 20}",
                "acquisition: ei, budget: 20, refine: 10001, refine_basis: bumps, refine_bumps: 5000}"),
       {"ci.yaml", "methods[0].refine_bumps", "5000", "nodes"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, refine: 40, refine_basis: wavelets}"),
       {"ci.yaml", "methods[0].refine_basis", "wavelets"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, theta_decoding: sharp}"),
       {"ci.yaml", "methods[0].theta_decoding", "sharp"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, theta_decoding: binary, binary_threshold: 1.5}"),
       {"ci.yaml", "methods[0].binary_threshold", "1.5"}},
      {replaced("acquisition: ei, budget: 20}", "acquisition: ei, budget: 20, posterior_temperature: 0}"),
       {"ci.yaml", "methods[0].posterior_temperature"}},
  };
  for (const Case& c : cases) {
    const std::string folder = study_folder(c.yaml);
    const std::string line = expect_clean_failure("experiment " + folder + "/ci.yaml -o " + folder + "/out", c.fragments);
    EXPECT_FALSE(fs::exists(folder + "/out/runs")) << line;
  }
}

}  // namespace
}  // namespace cardiobo
