// `cardiobo estimate` end to end on the shared 600-node heart with a tiny VAE trained by the CLI
// (3000 region-growing masks, 8 epochs, hidden 128) and a synthetic 150 ms measurement: the result
// file reads back with its trace, best θ, metrics and XDMF; a run resumed from its checkpoint
// reproduces an uninterrupted run's trace bit for bit (the reference: that uninterrupted run);
// every class of bad input fails with one error line and leaves existing files untouched.
// The quality of the estimates (five planted infarcts, median Dice) is EstimateQuality, in
// tests/regression/test_estimate_quality.cpp.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <unistd.h>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/inference/bayes_opt.hpp"
#include "cardiobo/forward/ecg_import.hpp"
#include "cardiobo/forward/forward_config.hpp"
#include "cardiobo/forward/forward_model.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/inference/estimator.hpp"
#include "cardiobo/io/config_reader.hpp"
#include "cardiobo/io/estimate_file.hpp"
#include "cardiobo/io/forward_config.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/prepared_file.hpp"
#include "cardiobo/io/recalibration_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;
using test::expect_clean_failure;
using test::run_cardiobo;

using test::file_bytes;

using test::estimate_inputs;
using test::kShort;
using test::read_trace;

/// −‖Y − ECG(θ)‖² with θ simulated as field @p column of a batch of @p batch copies — the CPU
/// simulator's arithmetic for a field depends on its place in the batch, not on the others'
/// values — summed in the order of ecg_misfit (estimator.hpp), which the driver uses.
double misfit_in_batch(const SimulationProblem& problem, const std::vector<double>& theta, long batch, long column,
                       const MatrixRM& measured) {
  MatrixRM fields(static_cast<long>(theta.size()), batch);
  for (long b = 0; b < batch; ++b) fields.col(b) = Eigen::Map<const Eigen::VectorXd>(theta.data(), fields.rows());
  const SimulationResult result = make_ensemble_simulator(cpu_device(), problem)->run(fields);
  const float* y = result.ecg.data() + column * result.samples() * result.leads;
  double sum = 0.0;
  for (long s = 0; s < result.samples(); ++s) {
    for (long l = 0; l < result.leads; ++l) {
      const double r = measured(s, l) - static_cast<double>(y[s * result.leads + l]);
      sum += r * r;
    }
  }
  return -sum;
}

class CliEstimate : public ::testing::Test {
 protected:
  void SetUp() override {
    const test::EstimateInputs& in = estimate_inputs();
    ASSERT_TRUE(in.ok) << in.log;
    heart = in.heart;
    vae = in.vae;
    measured = in.measured;
    dir = test::scratch_dir();
  }
  /// `estimate` of the shared measurement with @p extra flags (and its log when not @p quiet).
  std::string estimate(const std::string& output, const std::string& extra, bool quiet = true) const {
    return std::string(quiet ? "estimate -q " : "estimate ") + heart + " " + vae + " --ecg " + measured + " -o " + output + kShort + " " + extra;
  }
  std::string heart, vae, measured, dir;
};

TEST_F(CliEstimate, WritesAResultWithTraceBestThetaMetricsAndXdmf) {
  const std::string out = dir + "/est.h5";
  const auto start = std::chrono::steady_clock::now();
  const auto run = run_cardiobo(estimate(out, "--budget 20 --batch 4 --seed 7", false));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::printf("estimate, 20 evaluations in batches of 4: %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  for (const char* fragment : {"Dice", "RMSE", "GP fit + acquisition", "simulation"}) {
    EXPECT_NE(run.output.find(fragment), std::string::npos) << fragment << "\n" << run.output;
  }
  EXPECT_TRUE(fs::exists(dir + "/est.xdmf"));
  EXPECT_TRUE(fs::exists(out + ".checkpoint.h5"));
  EXPECT_FALSE(test::temporary_left(out));

  const h5::File file = h5::File::open_read(out);
  EXPECT_EQ(h5::read_meta(file).schema, "cardiobo.estimate");
  const BayesOptState trace = read_trace(out);
  ASSERT_EQ(trace.evaluations(), 20);
  // n0 = 5 for d = 2, then batches of 4 (the last one of 3): 1 + 4 iterations.
  EXPECT_EQ(trace.iterations, 5);
  EXPECT_EQ(std::count(trace.point_iteration.begin(), trace.point_iteration.end(), 0L), 5);
  EXPECT_TRUE(trace.hyperparameters.row(0).array().isNaN().all());
  EXPECT_TRUE(trace.hyperparameters.bottomRows(4).allFinite());
  EXPECT_TRUE(trace.values.allFinite());
  EXPECT_TRUE((trace.values.array() <= 0.0).all());  // minus a squared norm
  EXPECT_TRUE((trace.points.array().abs() <= 4.0).all());  // the box [−4, 4]^d
  const std::vector<double> best = file.read_vector<double>("/trace/best_value", 20);
  EXPECT_TRUE(std::is_sorted(best.begin(), best.end()));
  EXPECT_EQ(file.attribute_double("/best", "value"), trace.values.maxCoeff());
  const long n = test::shared_prepared_heart().nodes;
  const std::vector<double> theta = file.read_vector<double>("/best/theta", n);
  EXPECT_TRUE(std::all_of(theta.begin(), theta.end(), [](double t) { return t >= 0.15 && t <= 0.5; }));
  EXPECT_EQ(file.read_vector<double>("/trace/infarct_fraction", 20).size(), 20u);
  EXPECT_EQ(file.read_vector<double>("/truth/theta", n).size(), static_cast<size_t>(n));
  const double dice = file.attribute_double("/metrics", "dice"), rmse = file.attribute_double("/metrics", "rmse");
  EXPECT_GE(dice, 0.0);
  EXPECT_LE(dice, 1.0);
  EXPECT_GT(rmse, 0.0);
  EXPECT_LT(rmse, 0.35);  // the two tissue levels differ by 0.35
  EXPECT_EQ(file.attribute_int("/metrics", "evaluations"), 20);
  EXPECT_GT(file.attribute_double("/metrics", "seconds_simulation"), 0.0);
  EXPECT_GT(file.attribute_double("/metrics", "seconds_propose"), 0.0);
  EXPECT_EQ(file.attribute_string("/options", "acquisition"), "ei-post1");
  std::printf("metrics: Dice %.3f, RMSE %.4f, best f %.4g\n", dice, rmse, trace.values.maxCoeff());
  // P(infarct) per node, a probability, in the file and in the XDMF (docs/estimate.md).
  const std::vector<double> p = file.read_vector<double>("/uncertainty/infarct_probability", n);
  EXPECT_TRUE(std::all_of(p.begin(), p.end(), [](double v) { return v >= 0.0 && v <= 1.0; }));
  EXPECT_GE(file.attribute_double("/uncertainty", "effective_samples"), 1.0);
  EXPECT_NE(file_bytes(dir + "/est.xdmf").find("infarct_probability"), std::string::npos);
  EXPECT_NE(run.output.find("uncertainty: P(infarct)"), std::string::npos) << run.output;
}

TEST_F(CliEstimate, NoUncertaintyLeavesItOut) {
  const std::string out = dir + "/plain.h5";
  const auto run = run_cardiobo(estimate(out, "--budget 6 --no-uncertainty"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_FALSE(h5::File::open_read(out).exists("/uncertainty"));
  EXPECT_EQ(file_bytes(dir + "/plain.xdmf").find("infarct_probability"), std::string::npos);
}

TEST_F(CliEstimate, CalibrationMapsPInfarctThroughTheFileAndAnUnusableOneFailsFirst) {
  // A map of two blocks, linear between them: P' = 0.1 below 0.2, 0.7 above 0.8.
  RecalibrationFile map;
  map.map = {{0.0, 0.2, 0.8, 1.0}, {0.1, 0.1, 0.7, 0.7}};
  map.method = "bo-ei-post1";
  map.method_options = "kind=bo-vae";
  map.temperature = 1.0;
  map.studies = {"a-study"};
  map.cases = 3;
  map.nodes = 30;
  const std::string calibration = dir + "/calibration.h5";
  write_recalibration(calibration, map);
  const std::string out = dir + "/calibrated.h5";
  const auto run = run_cardiobo(estimate(out, "--budget 6 --calibration " + calibration));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const h5::File file = h5::File::open_read(out);
  const std::vector<double> raw = file.read_vector<double>("/uncertainty/infarct_probability", -1);
  const std::vector<double> calibrated = file.read_vector<double>("/uncertainty/infarct_probability_calibrated", -1);
  ASSERT_EQ(calibrated.size(), raw.size());
  long between = 0;
  for (size_t i = 0; i < raw.size(); ++i) {
    const double expected = raw[i] <= 0.2 ? 0.1 : raw[i] >= 0.8 ? 0.7 : 0.1 + (raw[i] - 0.2) / 0.6 * 0.6;
    EXPECT_NEAR(calibrated[i], expected, 1e-12) << "node " << i << ", P " << raw[i];
    between += raw[i] > 0.2 && raw[i] < 0.8;
  }
  EXPECT_GT(between, 0) << "no P between the blocks: the linear part is untested";
  EXPECT_NE(file.attribute_string("/uncertainty/infarct_probability_calibrated", "calibration").find("bo-ei-post1"),
            std::string::npos);
  EXPECT_NE(file_bytes(dir + "/calibrated.xdmf").find("infarct_probability_calibrated"), std::string::npos);

  // Another file's schema, a map that decreases, and a map without P to map: one line each, before
  // any simulation, nothing written.
  const std::string not_a_map = dir + "/not-a-map.h5";
  expect_clean_failure(estimate(not_a_map, "--budget 6 --calibration " + heart),
                       {heart, "cardiobo.recalibration"}, not_a_map);
  {
    h5::File broken = h5::File::open_write(calibration);
    broken.remove("/recalibration/calibrated");
    broken.write("/recalibration/calibrated", std::vector<double>{0.7, 0.7, 0.1, 0.1});
  }
  expect_clean_failure(estimate(not_a_map, "--budget 6 --calibration " + calibration),
                       {calibration, "calibrated", "decreases"}, not_a_map);
  expect_clean_failure(estimate(not_a_map, "--budget 6 --no-uncertainty --calibration " + calibration),
                       {"--calibration", "--no-uncertainty"}, not_a_map);
  map.method_options = "kind=fs optimiser=nlopt-bobyqa";
  write_recalibration(calibration, map);
  expect_clean_failure(estimate(not_a_map, "--budget 6 --calibration " + calibration),
                       {calibration, "method_options", "point estimates"}, not_a_map);
}

TEST_F(CliEstimate, ResumedRunReproducesTheUninterruptedTrace) {
  // n0 = 5 and q = 4: 13 = 5 + 2·4 ends on a batch boundary of the 21-evaluation run, so the first
  // 13 evaluations of both are the same proposals (a smaller last batch would not be).
  const std::string straight = dir + "/straight.h5", resumed = dir + "/resumed.h5";
  auto run = run_cardiobo(estimate(straight, "--budget 21 --batch 4 --seed 9"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = run_cardiobo(estimate(resumed, "--budget 13 --batch 4 --seed 9"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  ASSERT_EQ(read_trace(resumed).evaluations(), 13);
  run = run_cardiobo(estimate(resumed, "--budget 21 --batch 4 --seed 9 --resume"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const BayesOptState a = read_trace(straight), b = read_trace(resumed);
  EXPECT_EQ(b.evaluations(), 21);
  EXPECT_TRUE(same_trace(a, b));
  EXPECT_EQ(h5::File::open_read(straight).read_vector<double>("/best/theta", -1),
            h5::File::open_read(resumed).read_vector<double>("/best/theta", -1));
}

TEST_F(CliEstimate, WrittenThetaReproducesTheBestMisfitExactly) {
  // With q = 5 the best point was simulated as one field of a batch of five. The θ written must be
  // that field's θ (not the best z decoded again as a batch of one, which rounds differently in
  // the decoder's float32 GEMMs): simulated again at the same place in a batch of five — the CPU
  // simulator's arithmetic for one field does not depend on the others' values — its ECG misfit
  // equals the recorded best value to the last bit.
  const std::string out = dir + "/batch5.h5";
  const auto run = run_cardiobo(estimate(out, "--budget 15 --initial 5 --batch 5 --seed 11 --device cpu"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const h5::File file = h5::File::open_read(out);
  const std::vector<double> theta = file.read_vector<double>("/best/theta", -1);
  const BayesOptState trace = read_trace(out);
  const long best = trace.best_index();
  const long column = best % 5;  // batches of five from the first point on

  const Geometry geometry = read_geometry(heart);
  const ForwardConfig config = read_forward_config(
      ConfigNode::load(test::source_path("configs/simulation.yaml"), {parse_override("time.duration_ms=150")}));
  const SimulationProblem problem = make_problem(geometry.heart, read_prepared(heart), config);
  EXPECT_EQ(misfit_in_batch(problem, theta, 5, column, read_measurement(measured).ecg), trace.values(best))
      << "best evaluation " << best;

  // The estimate is a θ file wherever one is read: simulating it again gives that θ's field.
  EXPECT_EQ(read_theta(out, heart_identity(geometry.heart)),
            MatrixRM(Eigen::Map<const Eigen::VectorXd>(theta.data(), static_cast<long>(theta.size()))));
  const std::string again = dir + "/again.h5";
  const auto rerun = run_cardiobo("simulate -q " + heart + " --theta " + out + " --duration 150 -o " + again);
  ASSERT_EQ(rerun.exit_code, 0) << rerun.output;
  EXPECT_EQ(h5::File::open_read(again).read_vector<double>("/fields/0/theta", -1), theta);
}

TEST_F(CliEstimate, FitsAnImportedRecordingOfSomeElectrodes) {
  // A recording as a lab exports it: columns shuffled, in µV, 5 ms of baseline before the
  // stimulus, one lead excluded by hand and one with a dropped sample. Reference for the import:
  // the measurement's values of the kept leads, re-referenced to their mean (the CSV holds 9
  // significant digits, and the instants fall on the recording's samples). Reference for the
  // estimate: its best θ simulated again and scored against the imported leads with the
  // transfer rows of those electrodes, re-referenced alike; equal to the last bit.
  const Measurement m = read_measurement(measured);
  const long leads = m.ecg.cols();
  std::vector<long> order;
  for (long l = leads - 1; l >= 0; --l) order.push_back(l);
  const std::string csv = dir + "/recording.csv";
  {
    std::ofstream out(csv);
    out << "# exported by a mapping system\ntime_ms";
    for (long l : order) out << "," << m.electrode_names[static_cast<size_t>(l)];
    out << "\n";
    char cell[40];
    for (long s = 0; s < m.ecg.rows() + 5; ++s) {
      out << s;
      for (long l : order) {
        const long at = std::max(0L, s - 5);
        std::snprintf(cell, sizeof cell, ",%.9g", 1000.0 * m.ecg(at, l));
        out << ((l == 9 && s == 40) ? std::string(",") : std::string(cell));
      }
      out << "\n";
    }
  }
  const std::string imported = dir + "/imported.h5";
  const auto run_import = run_cardiobo("ecg import " + heart + " " + csv + " -o " + imported +
                                       " --units uV --start-ms 5 --exclude A02" + kShort);
  ASSERT_EQ(run_import.exit_code, 0) << run_import.output;
  EXPECT_NE(run_import.output.find("missing samples"), std::string::npos) << run_import.output;
  const Measurement in = read_measurement(imported);
  ASSERT_EQ(in.ecg.cols(), leads - 2);
  ASSERT_EQ(in.ecg.rows(), m.ecg.rows());
  std::vector<long> kept;
  for (long l = 0; l < leads; ++l) {
    if (l != 9 && m.electrode_names[static_cast<size_t>(l)] != "A02") kept.push_back(l);
  }
  const double peak = m.ecg.cwiseAbs().maxCoeff();
  for (long s = 0; s < m.ecg.rows(); ++s) {
    double mean = 0.0;
    for (long l : kept) mean += m.ecg(s, l) / static_cast<double>(kept.size());
    for (size_t k = 0; k < kept.size(); ++k) {
      ASSERT_EQ(in.electrode_names[k], m.electrode_names[static_cast<size_t>(kept[k])]);
      EXPECT_NEAR(in.ecg(s, static_cast<long>(k)), m.ecg(s, kept[k]) - mean, 2e-9 * peak) << s << " " << k;
    }
  }
  EXPECT_EQ(in.times_ms, m.times_ms);

  const std::string out = dir + "/subset.h5";
  const auto run = run_cardiobo("estimate " + heart + " " + vae + " --ecg " + imported + " -o " + out + kShort +
                                " --budget 8 --seed 3 --no-uncertainty --device cpu");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const BayesOptState trace = read_trace(out);
  const Geometry geometry = read_geometry(heart);
  const std::vector<double> theta = h5::File::open_read(out).read_vector<double>("/best/theta", -1);
  const ForwardConfig config = read_forward_config(
      ConfigNode::load(test::source_path("configs/simulation.yaml"), {parse_override("time.duration_ms=150")}));
  SimulationProblem problem = make_problem(geometry.heart, read_prepared(heart), config);
  problem.transfer = restrict_transfer(problem.transfer, measured_electrodes(in.electrode_names, geometry.electrodes.names, imported));
  // The initial design (n0 = 5 for d = 2) runs as one batch, then one point at a time.
  const long best = trace.best_index();
  const long batch = best < 5 ? 5 : 1, column = best < 5 ? best : 0;
  EXPECT_EQ(misfit_in_batch(problem, theta, batch, column, in.ecg), trace.values(best)) << "best evaluation " << best;
}

TEST_F(CliEstimate, ReportIsOneSelfContainedPageWhoseFitReproducesTheMisfit) {
  // tools/report.py simulates the estimate's θ again with the estimate's own forward config: the
  // misfit of that fit must be the one the estimate recorded (up to the order the ECG sums run
  // in a batch of one instead of the batch the best point was simulated in: 1e-6 relative).
  const std::string out = dir + "/reported.h5", page = dir + "/reported.html";
  const auto run = run_cardiobo(estimate(out, "--budget 8 --batch 2 --seed 5"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto report = test::run_command("/usr/bin/python3 " + test::source_path("tools/report.py") + " " + out +
                                        " -o " + page + " --cardiobo " + test::cardiobo_executable() + " --vae " + vae);
  ASSERT_EQ(report.exit_code, 0) << report.output;
  const std::string html = file_bytes(page);
  long images = 0;
  for (size_t at = html.find("data:image/png;base64,"); at != std::string::npos; at = html.find("data:image/png;base64,", at + 1)) {
    ++images;
  }
  EXPECT_EQ(images, 6) << "fitted ECG, θ, truth, P(infarct), BO trace, latent search";
  EXPECT_EQ(html.find("not drawn"), std::string::npos) << report.output;
  const std::string fit_mark = "simulated again: ‖Y − Ŷ‖² = ", recorded_mark = "the estimate recorded ";
  const size_t fit_at = html.find(fit_mark), recorded_at = html.find(recorded_mark);
  ASSERT_NE(fit_at, std::string::npos) << report.output;
  ASSERT_NE(recorded_at, std::string::npos);
  const double fitted = std::stod(html.substr(fit_at + fit_mark.size()));
  const double recorded = std::stod(html.substr(recorded_at + recorded_mark.size()));
  const double best = -h5::File::open_read(out).attribute_double("/best", "value");
  EXPECT_NEAR(recorded, best, 1e-8 * best) << "printed to 9 digits";
  EXPECT_NEAR(fitted, recorded, 1e-5 * recorded);
}

TEST_F(CliEstimate, RefusesBadInputWithOneLineAndTouchesNothing) {
  const std::string out = dir + "/est.h5";
  const Measurement good = read_measurement(measured);

  Measurement renamed = good;  // a lead that is not an electrode of this torso
  renamed.electrode_names[3] = "Z99";
  const std::string leads = dir + "/leads.h5";
  write_measurement(leads, renamed, "", 1);
  expect_clean_failure("estimate " + heart + " " + vae + " --ecg " + leads + " -o " + out + kShort,
                       {leads, "/electrode_names", "'Z99' is not an electrode of this torso"}, out);

  // The measurement is 150 ms; simulating 100 ms samples differently.
  expect_clean_failure("estimate " + heart + " " + vae + " --ecg " + measured + " -o " + out +
                           " --set time.duration_ms=100",
                       {measured, "/times_ms", "151 samples"}, out);

  Measurement nan = good;
  nan.ecg(3, 5) = std::nan("");
  const std::string nan_path = dir + "/nan.h5";
  write_measurement(nan_path, nan, "", 1);
  expect_clean_failure("estimate " + heart + " " + vae + " --ecg " + nan_path + " -o " + out + kShort,
                       {nan_path, "/ecg", "not finite"}, out);

  expect_clean_failure("estimate " + heart + " " + estimate_inputs().other_vae + " --ecg " + measured + " -o " + out +
                           kShort,
                       {estimate_inputs().other_vae, "another heart"}, out);
  expect_clean_failure(estimate(out, "--budget 3"), {"--budget 3", "initial design of 5"}, out);
  expect_clean_failure(estimate(dir + "/missing/est.h5", "--budget 6"), {dir + "/missing"}, dir + "/missing/est.h5");

  // A corrupt checkpoint: one line, and the file is left as it was.
  const std::string checkpoint = out + ".checkpoint.h5";
  std::ofstream(checkpoint) << "not an HDF5 file\n";
  const std::string before = file_bytes(checkpoint);
  expect_clean_failure(estimate(out, "--budget 6 --resume"), {checkpoint}, out);
  EXPECT_EQ(file_bytes(checkpoint), before);
  fs::remove(checkpoint);
  // No checkpoint yet (a run killed before its first): --resume starts afresh, so that a requeued
  // job's one command works whenever it was killed.
  const auto afresh = run_cardiobo(estimate(out, "--budget 6 --batch 1 --resume"));
  ASSERT_EQ(afresh.exit_code, 0) << afresh.output;
  EXPECT_EQ(read_trace(out).evaluations(), 6);
  // A finished estimate whose checkpoint is gone cannot be continued, and is not replaced.
  fs::remove(checkpoint);
  const std::string estimated = file_bytes(out);
  expect_clean_failure(estimate(out, "--budget 8 --batch 1 --resume"), {checkpoint, "no checkpoint to resume " + out});
  EXPECT_EQ(file_bytes(out), estimated);
  fs::remove(out);

  // A checkpoint of other options: refused, and the checkpoint stays as it was.
  auto run = run_cardiobo(estimate(out, "--budget 6 --batch 1"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const std::string finished = file_bytes(out), saved = file_bytes(checkpoint);
  // Nor is it overwritten by a run that does not say --resume.
  expect_clean_failure(estimate(out, "--budget 6 --batch 1"), {checkpoint, "a checkpoint of an earlier run exists"});
  EXPECT_EQ(file_bytes(checkpoint), saved);
  expect_clean_failure(estimate(out, "--budget 8 --batch 2 --resume"), {checkpoint, "/options@batch_size"});
  expect_clean_failure(estimate(out, "--budget 8 --seed 2 --resume"), {checkpoint, "/options@seed"});
  expect_clean_failure(estimate(out, "--budget 8 --resume --set model.k=8.5"), {checkpoint, "/inputs@forward_config"});
  expect_clean_failure(estimate(out, "--budget 8 --gp-noise-min 1e-3 --resume"), {checkpoint, "/options@gp_noise_min"});
  expect_clean_failure(estimate(out, "--budget 8 --gp-refit-every 1 --resume"), {checkpoint, "/options@gp_refit_every"});
  expect_clean_failure(estimate(out, "--budget 8 --theta-decoding binary --resume"), {checkpoint, "/options@theta_decoding"});
  EXPECT_EQ(file_bytes(checkpoint), saved);
  EXPECT_EQ(file_bytes(out), finished);

  // A damaged trace is named, not taken: a negative iteration count, a point outside the box or
  // not finite, a point from an iteration that never ran.
  auto damaged = [&](const std::string& name, const std::function<void(h5::File&)>& damage) {
    const std::string path = dir + "/" + name + ".h5";
    fs::copy_file(out, path, fs::copy_options::overwrite_existing);
    fs::copy_file(checkpoint, path + ".checkpoint.h5", fs::copy_options::overwrite_existing);
    h5::File file = h5::File::open_write(path + ".checkpoint.h5");
    damage(file);
    return path;
  };
  const long n = read_estimate_checkpoint(checkpoint).state.evaluations();
  MatrixRM points = read_estimate_checkpoint(checkpoint).state.points;
  const std::string negative = damaged("negative", [](h5::File& f) { f.set_attribute("/trace", "iterations", std::int64_t{-1}); });
  expect_clean_failure(estimate(negative, "--budget 8 --batch 1 --resume"), {"/trace@iterations: -1 is negative"});
  points(2, 1) = 9.0;
  const std::string outside = damaged("outside", [&](h5::File& f) { f.write_matrix("/trace/points", points); });
  expect_clean_failure(estimate(outside, "--budget 8 --batch 1 --resume"), {"/trace/points: evaluation 2", "search box"});
  points(2, 1) = std::nan("");
  const std::string not_finite = damaged("not_finite", [&](h5::File& f) { f.write_matrix("/trace/points", points); });
  expect_clean_failure(estimate(not_finite, "--budget 8 --batch 1 --resume"), {"/trace/points: evaluation 2", "nan"});
  std::vector<std::int64_t> iterations(static_cast<size_t>(n), 0);
  iterations.back() = 99;
  const std::string future = damaged("future", [&](h5::File& f) { f.write("/trace/iteration", iterations); });
  expect_clean_failure(estimate(future, "--budget 8 --batch 1 --resume"), {"/trace/iteration", "from iteration 99"});

  // The GP fit's options reach every fit of the run and are recorded with it.
  const std::string floored = dir + "/floored.h5";
  run = run_cardiobo(estimate(floored, "--budget 8 --gp-noise-min 1e-3 --gp-refit-every 1 --no-uncertainty"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const EstimateCheckpoint record = read_estimate_checkpoint(floored + ".checkpoint.h5");
  EXPECT_EQ(record.options.gp_noise_min, 1e-3);
  EXPECT_EQ(record.options.gp_refit_every, 1);
  long fits = 0;
  for (long r = 0; r < record.state.hyperparameters.rows(); ++r) {
    const Eigen::VectorXd theta = record.state.hyperparameters.row(r).transpose();
    if (!theta.allFinite()) continue;
    ++fits;
    EXPECT_GE(theta(theta.size() - 1), std::log(1e-3) - 1e-9) << "iteration " << r;
  }
  EXPECT_EQ(fits, 3);

  // The binary decoding: the best θ has the two levels of the masks; the decoding is recorded
  // with the run, and the tempered posterior's temperature too.
  const std::string binary = dir + "/binary.h5";
  run = run_cardiobo(estimate(binary, "--budget 8 --theta-decoding binary --binary-threshold 0.4 --posterior-temperature 50"));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_EQ(to_string(read_estimate_checkpoint(binary + ".checkpoint.h5").options.decoding), "binary@0.4");
  const h5::File file = h5::File::open_read(binary);
  for (const double theta : file.read_vector<double>("/best/theta", -1)) {
    EXPECT_TRUE(theta == kHealthyTheta || theta == kInfarctTheta) << theta;
  }
  EXPECT_EQ(file.attribute_double("/uncertainty", "temperature"), 50.0);
  expect_clean_failure(estimate(dir + "/bad.h5", "--budget 8 --theta-decoding sharp"), {"--theta-decoding", "sharp"});
}

}  // namespace
}  // namespace cardiobo
