// The library's study runner (study_runner.hpp) with its runs kept in memory: every run ends in
// the store, a second start runs nothing, a run resumed from any checkpoint ends with the bits of
// the uninterrupted one, and a kept run of other options is refused by its place.

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/study/study_runner.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "cardiobo/support/counter_rng.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

/// Runs kept in maps, every checkpoint remembered in the order it was saved.
class MemoryStore : public StudyRunStore {
 public:
  std::map<std::string, StudyRun> finished_runs, checkpoints;
  std::vector<StudyRun> saved_checkpoints;
  long finished_saves = 0;

  std::optional<StudyRun> finished(const std::string& case_id, const std::string& method) override {
    return find(finished_runs, case_id, method);
  }
  std::optional<StudyRun> checkpoint(const std::string& case_id, const std::string& method) override {
    return find(checkpoints, case_id, method);
  }
  void save_checkpoint(const StudyRun& run) override {
    checkpoints[run.case_id + "/" + run.method] = run;
    saved_checkpoints.push_back(run);
  }
  void save_finished(const StudyRun& run) override {
    finished_runs[run.case_id + "/" + run.method] = run;
    checkpoints.erase(run.case_id + "/" + run.method);
    ++finished_saves;
  }
  std::string where(const std::string& case_id, const std::string& method, bool checkpoint) const override {
    return "memory:" + case_id + "/" + method + (checkpoint ? " (checkpoint)" : "");
  }

 private:
  static std::optional<StudyRun> find(const std::map<std::string, StudyRun>& runs, const std::string& case_id,
                                      const std::string& method) {
    const auto found = runs.find(case_id + "/" + method);
    if (found == runs.end()) return std::nullopt;
    return found->second;
  }
};

/// One heart (the shared 600-node one, 60 ms), one case of segment 7, FS and FH at small budgets.
StudyConfig small_study() {
  StudyConfig study;
  study.name = "memory";
  study.source = "memory.yaml";
  study.hearts.push_back({"small", "", {}, ""});
  study.cases.push_back({"small-7", "small", {7}});
  study.seed = 11;
  StudyMethod fs;
  fs.name = "fs";
  fs.kind = StudyMethodKind::Segments;
  fs.segments.budget = 45;
  StudyMethod fh;
  fh.name = "fh";
  fh.kind = StudyMethodKind::Hierarchy;
  fh.hierarchy.budget = 40;
  fh.hierarchy.initial_partitions = 4;
  fh.hierarchy.evaluations_per_partition = 6;
  fh.hierarchy.max_active = 4;
  fh.hierarchy.min_partition_nodes = 20;
  study.methods = {fs, fh};
  study.reference_method = "fs";
  return study;
}

std::vector<StudyHeartInputs> small_hearts() {
  const auto& shared = test::shared_prepared_heart();
  std::vector<StudyHeartInputs> hearts(1);
  hearts[0].spec = small_study().hearts[0];
  StudySimulatedHeart& model = hearts[0].model;
  model.geometry = read_geometry(shared.prepared);
  const ForwardConfig config = read_forward_config(
      ConfigNode::load(test::source_path("configs/simulation.yaml"), {parse_override("time.duration_ms=60")}));
  const SimulationProblem problem = make_problem(model.geometry.heart, read_prepared(shared.prepared), config);
  model.simulator = make_ensemble_simulator(cpu_device(), problem);
  model.leads = problem.leads();
  model.samples = problem.steps() / problem.steps_per_sample() + 1;
  return hearts;
}

bool same_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), static_cast<size_t>(a.size()) * sizeof(double)) == 0;
}

class StudyRunner : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(test::shared_prepared_heart().ok) << test::shared_prepared_heart().log; }
};

TEST_F(StudyRunner, KeepsEveryRunInItsStoreAndASecondStartRunsNothing) {
  const StudyConfig study = small_study();
  std::vector<StudyHeartInputs> hearts = small_hearts();
  MemoryStore store;
  const std::vector<StudyRun> runs = run_study(study, hearts, store, Communicator::world());
  ASSERT_EQ(runs.size(), 2u);
  for (const StudyRun& run : runs) {
    EXPECT_TRUE(run.finished) << run.method;
    ASSERT_TRUE(run.metrics) << run.method;
    EXPECT_GT(run.report.evaluations(), 0) << run.method;
    EXPECT_LE(run.report.evaluations(), run.report.budget) << run.method;
    EXPECT_EQ(run.case_id, "small-7");
  }
  EXPECT_EQ(runs[0].method, "fs");
  EXPECT_EQ(runs[1].method, "fh");
  EXPECT_EQ(store.finished_saves, 2);
  EXPECT_TRUE(store.checkpoints.empty());

  const std::vector<StudyRun> again = run_study(study, hearts, store, Communicator::world());
  EXPECT_EQ(store.finished_saves, 2) << "a finished run was run again";
  ASSERT_EQ(again.size(), runs.size());
  for (size_t r = 0; r < runs.size(); ++r) EXPECT_TRUE(same_bits(again[r].report.values, runs[r].report.values));
}

TEST_F(StudyRunner, ARunResumedFromACheckpointEndsWithTheBitsOfTheUninterruptedOne) {
  const StudyConfig study = small_study();
  std::vector<StudyHeartInputs> hearts = small_hearts();
  MemoryStore whole;
  StudyRunOptions every_tell;
  every_tell.checkpoint_interval_s = 0.0;
  const std::vector<StudyRun> uninterrupted = run_study(study, hearts, whole, Communicator::world(), every_tell);
  const StudyRun* fh_middle = nullptr;
  for (const StudyRun& saved : whole.saved_checkpoints) {
    if (saved.method == "fh" && saved.report.evaluations() >= uninterrupted[1].report.evaluations() / 2) {
      fh_middle = &saved;
      break;
    }
  }
  ASSERT_NE(fh_middle, nullptr) << "no FH checkpoint past half its run among " << whole.saved_checkpoints.size();
  ASSERT_LT(fh_middle->report.evaluations(), uninterrupted[1].report.evaluations());

  MemoryStore resumed;
  resumed.finished_runs["small-7/fs"] = uninterrupted[0];
  resumed.checkpoints["small-7/fh"] = *fh_middle;
  const std::vector<StudyRun> runs = run_study(study, hearts, resumed, Communicator::world(), every_tell);
  EXPECT_EQ(resumed.finished_saves, 1) << "only FH was left to run";
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_TRUE(same_bits(runs[1].report.values, uninterrupted[1].report.values));
  EXPECT_TRUE(same_bits(runs[1].report.best_theta, uninterrupted[1].report.best_theta));
  EXPECT_EQ(runs[1].report.stop_reason, uninterrupted[1].report.stop_reason);
}

TEST_F(StudyRunner, RefusesAKeptRunOfOtherOptionsNamingItsPlace) {
  StudyConfig study = small_study();
  std::vector<StudyHeartInputs> hearts = small_hearts();
  study.methods.resize(1);  // FS alone
  MemoryStore store;
  run_study(study, hearts, store, Communicator::world());
  study.methods[0].segments.budget = 50;
  try {
    run_study(study, hearts, store, Communicator::world());
    FAIL() << "a run of budget 45 was taken for a study of budget 50";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("memory:small-7/fs: @options"), std::string::npos) << message;
  }
}

TEST_F(StudyRunner, EveryRunCarriesTheMisfitOfTheTruthItselfOnTheModelHeart) {
  StudyConfig study = small_study();
  std::vector<StudyHeartInputs> hearts = small_hearts();
  study.methods.resize(1);  // FS alone
  MemoryStore store;
  const std::vector<StudyRun> runs = run_study(study, hearts, store, Communicator::world());
  ASSERT_EQ(runs.size(), 1u);
  // Independently: the truth simulated alone, the case's noise drawn again from its seed; the
  // misfit of the truth is then minus the noise's energy.
  const Heart& heart = hearts[0].model.geometry.heart;
  MatrixRM theta(heart.size(), 1);
  theta.col(0) = infarct_theta(heart, infarct_specification(study.cases[0]));
  const SimulationResult clean = hearts[0].model.simulator->run(theta);
  const MatrixRM signal = clean.ecg_of(0);
  MatrixRM noisy = signal;
  add_measurement_noise(noisy, study.snr_db, derive_seed(study.seed, 0));
  const double noise_energy = (noisy - signal).squaredNorm();
  EXPECT_NEAR(runs[0].truth_value, -noise_energy, 1e-9 * noise_energy);
  EXPECT_NEAR(noise_energy, signal.squaredNorm() * std::pow(10.0, -study.snr_db / 10.0), 0.1 * noise_energy);
  EXPECT_TRUE(std::isnan(runs[0].vae_reconstruction_value)) << "FS has no VAE here";
  EXPECT_EQ(store.finished_runs.at("small-7/fs").truth_value, runs[0].truth_value);
  // The healthy heart against the same measurement: the infarct's share of the ECG comes on top
  // of the noise.
  theta.col(0).setConstant(kHealthyTheta);
  const double healthy = (noisy - hearts[0].model.simulator->run(theta).ecg_of(0)).squaredNorm();
  EXPECT_NEAR(runs[0].healthy_value, -healthy, 1e-9 * healthy);
  EXPECT_LT(runs[0].healthy_value, runs[0].truth_value);

  // A run kept from before the misfits were recorded gets them written into its record at the
  // next start, without running again.
  store.finished_runs.at("small-7/fs").truth_value = std::numeric_limits<double>::quiet_NaN();
  const long saves = store.finished_saves;
  const std::vector<StudyRun> again = run_study(study, hearts, store, Communicator::world());
  EXPECT_EQ(store.finished_saves, saves + 1);
  EXPECT_EQ(store.finished_runs.at("small-7/fs").truth_value, runs[0].truth_value);
  store.finished_runs.at("small-7/fs").healthy_value = std::numeric_limits<double>::quiet_NaN();
  run_study(study, hearts, store, Communicator::world());
  EXPECT_EQ(store.finished_saves, saves + 2);
  EXPECT_EQ(store.finished_runs.at("small-7/fs").healthy_value, runs[0].healthy_value);
  EXPECT_TRUE(same_bits(again[0].report.values, runs[0].report.values));
}

TEST_F(StudyRunner, ACaseOfAGivenThetaIsMeasuredFromItAndAThetaOfTheWrongSizeIsRefused) {
  StudyConfig study = small_study();
  std::vector<StudyHeartInputs> hearts = small_hearts();
  study.methods.resize(1);  // FS alone
  const Heart& heart = hearts[0].model.geometry.heart;
  // A round scar that is no union of segments: the nodes within 12 mm of node 0.
  Eigen::VectorXd scar = Eigen::VectorXd::Constant(heart.size(), kHealthyTheta);
  for (long i = 0; i < heart.size(); ++i) {
    if ((heart.nodes.row(i) - heart.nodes.row(0)).norm() < 12.0) scar(i) = 0.5;
  }
  ASSERT_GT((scar.array() > 0.3).count(), 10);
  StudyCase scar_case;
  scar_case.id = "small-scar";
  scar_case.heart = "small";
  scar_case.theta_file = "scar.h5";
  scar_case.theta = scar;
  study.cases = {scar_case};
  MemoryStore store;
  const std::vector<StudyRun> runs = run_study(study, hearts, store, Communicator::world());
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_TRUE(same_bits(runs[0].truth, scar)) << "the run's truth is not the given θ";
  EXPECT_TRUE(runs[0].segments.empty());
  ASSERT_TRUE(runs[0].metrics);

  for (const Eigen::VectorXd& bad : {Eigen::VectorXd(scar.head(heart.size() - 1)),
                                     Eigen::VectorXd(scar.array() * std::numeric_limits<double>::quiet_NaN())}) {
    study.cases[0].theta = bad;
    MemoryStore empty;
    try {
      run_study(study, hearts, empty, Communicator::world());
      FAIL() << "a θ of " << bad.size() << " values was taken";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find("case small-scar: theta scar.h5"), std::string::npos) << error.what();
    }
    EXPECT_TRUE(empty.finished_runs.empty());
  }
}

}  // namespace
}  // namespace cardiobo
