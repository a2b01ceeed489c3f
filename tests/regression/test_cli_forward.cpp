// `cardiobo prepare` and `cardiobo simulate` end to end: the happy path on a small heart (the
// files it writes, their shapes and the XDMF beside them), every class of bad input (one error
// line naming the file and field, non-zero exit, no output written), existing files left byte for
// byte unchanged by a failed run, and the calibration of the diffusion coefficients.
//
// One geometry (600 nodes) is prepared once without calibration and shared (prepare costs ~3 s,
// almost all of it the BEM; calibration adds ~20 s and runs in one test only); tests that damage
// a heart file work on a copy. The simulations run 60 ms, enough for the stimulus and the first
// activation, so everything but the calibration takes a few seconds.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unistd.h>

#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/support/version.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;
using test::run_cardiobo;
using test::write_file;

constexpr double kDurationMs = 60.0;
constexpr double kSampleMs = 1.0;  // time.sample_interval_ms of the embedded simulation.yaml
constexpr long kElectrodes = 120;
constexpr const char* kNoCalibration = " --set conductivity.calibrate=false";


/// True when @p path holds exactly @p bytes (a bool, so that a failure does not print megabytes).
bool unchanged(const std::string& path, const std::string& bytes) { return test::file_bytes(path) == bytes; }



/// Sets an environment variable for the commands a test runs, restoring it afterwards.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value, 1);
  }
  ~ScopedEnvironment() {
    if (old_.empty()) {
      ::unsetenv(name_.c_str());
    } else {
      ::setenv(name_.c_str(), old_.c_str(), 1);
    }
  }
  ScopedEnvironment(const ScopedEnvironment&) = delete;
  ScopedEnvironment& operator=(const ScopedEnvironment&) = delete;

 private:
  std::string name_, old_;
};

class CliForward : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = test::scratch_dir();
    ASSERT_TRUE(test::shared_prepared_heart().ok) << test::shared_prepared_heart().log;
    heart = test::shared_prepared_heart().prepared;
    nodes = test::shared_prepared_heart().nodes;
  }
  /// A private copy of the prepared heart (for tests that damage it).
  std::string copy_of_heart(const std::string& name = "heart.h5") const {
    const std::string path = dir + "/" + name;
    fs::copy_file(heart, path, fs::copy_options::overwrite_existing);
    return path;
  }
  /// `simulate` of the shared heart with a short duration and the given extra arguments.
  std::string simulate(const std::string& arguments) const {
    return "simulate -q " + heart + " --duration " + std::to_string(static_cast<int>(kDurationMs)) + " " + arguments;
  }
  std::string theta_file(const std::string& name, const MatrixRM& theta) const {
    const std::string path = dir + "/" + name;
    write_theta(path, theta, "", 1);
    return path;
  }
  // The commands run on one OpenMP thread, as ctest runs every test (tests/CMakeLists.txt), also
  // when the binary is run by hand: a 600-node heart (or the 720-node calibration slab) is too
  // little work per time step for a second thread to pay off, and when the second core is busy
  // every step's barrier waits for the scheduler (a 60 ms simulation took 5-15 s, not 0.1 s).
  ScopedEnvironment one_thread{"OMP_NUM_THREADS", "1"};
  std::string dir, heart;
  long nodes = 0;
};

// ---------------------------------------------------------------------------------------------
// The happy path

TEST_F(CliForward, PrepareThenSimulateTwoInfarctFields) {
  // Reference: the file-format contract (docs/file-formats.md) — T = duration / sample + 1 samples
  // at 0, 1, …, 60 ms; θ per field exactly the infarct rule (θ = 0.5 on the listed segments,
  // healthy 0.15 elsewhere), compared exactly since both are the same literal doubles.
  const std::string out = dir + "/S.h5";
  const auto run = run_cardiobo(simulate("--infarct \"segments=7,8 theta=0.5\" --infarct \"segments=13 theta=0.4\" -o " + out));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_FALSE(test::temporary_left(out));
  ASSERT_TRUE(fs::exists(dir + "/S.xdmf"));

  const Geometry geometry = read_geometry(heart);
  const h5::File file = h5::File::open_read(out);
  EXPECT_EQ(h5::read_meta(file).schema, kSimulationSchema);
  EXPECT_EQ(file.attribute_int("/fields", "count"), 2);
  EXPECT_FALSE(file.exists("/fields/2"));
  const long samples = std::lround(kDurationMs / kSampleMs) + 1;
  const auto times = file.read_vector<double>("/ecg/times_ms", samples);
  for (long s = 0; s < samples; ++s) EXPECT_NEAR(times[static_cast<size_t>(s)], s * kSampleMs, 1e-9) << "sample " << s;
  EXPECT_EQ(file.read_strings("/ecg/electrode_names"), geometry.electrodes.names);

  const std::vector<std::vector<int>> infarct_segments = {{7, 8}, {13}};
  const std::vector<double> infarct_theta_value = {0.5, 0.4};
  for (long b = 0; b < 2; ++b) {
    SCOPED_TRACE("field " + std::to_string(b));
    const std::string group = "/fields/" + std::to_string(b);
    const auto theta = file.read_vector<double>(group + "/theta", nodes);
    long infarcted = 0;
    for (long i = 0; i < nodes; ++i) {
      const int segment = geometry.heart.segment[static_cast<size_t>(i)];
      const auto& listed = infarct_segments[static_cast<size_t>(b)];
      const bool in_infarct = std::find(listed.begin(), listed.end(), segment) != listed.end();
      infarcted += in_infarct ? 1 : 0;
      EXPECT_EQ(theta[static_cast<size_t>(i)], in_infarct ? infarct_theta_value[static_cast<size_t>(b)] : kHealthyTheta)
          << "node " << i << " (segment " << segment << ")";
    }
    EXPECT_GT(infarcted, 0);
    const auto ecg = file.read_matrix<double>(group + "/ecg", samples, kElectrodes);
    EXPECT_TRUE(ecg.allFinite());
    EXPECT_GT(ecg.cwiseAbs().maxCoeff(), 0.0) << "a silent ECG: the stimulus did not excite the heart";
    const auto ecg12 = file.read_matrix<double>(group + "/ecg12", samples, 12);
    EXPECT_TRUE(ecg12.allFinite());
    // 12-lead = Mason-Likar matrix · the 120 stored electrodes, both products in double from the
    // same float32 values: only the summation order can differ.
    const Eigen::MatrixXd expected12 = ecg * geometry.leads12.matrix.transpose();
    EXPECT_LT((ecg12 - expected12).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + expected12.cwiseAbs().maxCoeff()));
    const auto activation = file.read_vector<double>(group + "/activation_ms", nodes);
    const auto repolarisation = file.read_vector<double>(group + "/repolarisation_ms", nodes);
    long activated = 0;
    for (long i = 0; i < nodes; ++i) {
      const double t = activation[static_cast<size_t>(i)];
      if (std::isnan(t)) continue;  // not reached within 60 ms
      ++activated;
      EXPECT_GE(t, 0.0) << "node " << i;
      EXPECT_LE(t, kDurationMs) << "node " << i;
      const double r = repolarisation[static_cast<size_t>(i)];
      if (!std::isnan(r)) EXPECT_GT(r, t) << "node " << i;
    }
    EXPECT_GT(activated, 0) << "no node activated";
  }

  // `info` describes both files; the heart file still carries a complete, valid geometry.
  const auto heart_info = run_cardiobo("info " + heart);
  ASSERT_EQ(heart_info.exit_code, 0) << heart_info.output;
  for (const std::string expected : {"cardiobo.heart v1", "/operators/", "/operators/diffusion/", "/ecg/transfer  float64  [120 x",
                                     "/heart/nodes  float64"}) {
    EXPECT_NE(heart_info.output.find(expected), std::string::npos) << expected << "\n" << heart_info.output;
  }
  const auto sim_info = run_cardiobo("info " + out);
  ASSERT_EQ(sim_info.exit_code, 0) << sim_info.output;
  const std::string ecg_shape = "[" + std::to_string(samples) + " x 120]";
  for (const std::string& expected : std::vector<std::string>{"cardiobo.simulation v1", "/fields/0/ecg  float32  " + ecg_shape,
                                                              "/fields/1/ecg  float32  " + ecg_shape, "/ecg/times_ms  float64"}) {
    EXPECT_NE(sim_info.output.find(expected), std::string::npos) << expected << "\n" << sim_info.output;
  }
  const auto exported = run_cardiobo("export -q " + heart + " --torso " + dir + "/t.obj");
  EXPECT_EQ(exported.exit_code, 0) << exported.output;
  EXPECT_TRUE(fs::exists(dir + "/t.obj"));
  // prepare left every geometry dataset as geometry wrote it (exact: a copy, not a recomputation).
  const Geometry before = read_geometry(test::shared_prepared_heart().geometry);
  EXPECT_EQ(before.heart.nodes, geometry.heart.nodes);
  EXPECT_EQ(before.heart.segment, geometry.heart.segment);
  EXPECT_EQ(before.torso.triangles, geometry.torso.triangles);
  EXPECT_EQ(before.electrodes.positions, geometry.electrodes.positions);

  if (fs::exists("/usr/bin/python3")) {
    EXPECT_EQ(std::system(("/usr/bin/python3 " + test::source_path("tools/check_xdmf.py") + " " + dir + "/S.xdmf > /dev/null").c_str()),
              0);
  }
}

TEST_F(CliForward, ThetaFileFieldsMatchTheSameInfarcts) {
  // Reference: the --infarct run. A 2×N θ file holding the same two fields in swapped order must
  // give the same fields swapped. Every field goes through the same per-node, per-field
  // operations whatever its column, so activation times agree exactly; the ECG product H·u may
  // sum in another order by column (1e-6 of the peak covers float32 reordering of N = 600 terms).
  // float64 against float32: both resolve the same wave; float32 rounding (6e-8 per operation)
  // accumulated over 1920 steps stays below 1e-4 of the ECG peak and 0.01 ms in activation
  // (a third of the 0.031 ms step).
  const std::string by_infarct = dir + "/infarct.h5";
  ASSERT_EQ(run_cardiobo(simulate("--infarct \"segments=7,8\" --infarct \"segments=15,16 theta=0.45\" -o " + by_infarct)).exit_code, 0);
  const Geometry geometry = read_geometry(heart);
  MatrixRM theta(nodes, 2);
  theta.col(0) = infarct_theta(geometry.heart, "segments=15,16 theta=0.45");
  theta.col(1) = infarct_theta(geometry.heart, "segments=7,8");
  const std::string thetas = theta_file("theta.h5", theta);
  const std::string by_file = dir + "/file.h5";
  const auto run = run_cardiobo(simulate("--theta " + thetas + " -o " + by_file));
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const std::string by_file64 = dir + "/file64.h5";
  ASSERT_EQ(run_cardiobo(simulate("--theta " + thetas + " --precision float64 -o " + by_file64)).exit_code, 0);

  const h5::File a = h5::File::open_read(by_infarct), b = h5::File::open_read(by_file), c = h5::File::open_read(by_file64);
  const long samples = std::lround(kDurationMs / kSampleMs) + 1;
  for (long field = 0; field < 2; ++field) {
    SCOPED_TRACE("field " + std::to_string(field));
    const std::string mine = "/fields/" + std::to_string(field), theirs = "/fields/" + std::to_string(1 - field);
    EXPECT_EQ(b.read_vector<double>(mine + "/theta", nodes), a.read_vector<double>(theirs + "/theta", nodes));
    const auto ecg_a = a.read_matrix<double>(theirs + "/ecg", samples, kElectrodes);
    const auto ecg_b = b.read_matrix<double>(mine + "/ecg", samples, kElectrodes);
    const auto ecg_c = c.read_matrix<double>(mine + "/ecg", samples, kElectrodes);
    const double peak = ecg_a.cwiseAbs().maxCoeff();
    ASSERT_GT(peak, 0.0);
    EXPECT_LE((ecg_a - ecg_b).cwiseAbs().maxCoeff(), 1e-6 * peak);
    EXPECT_LE((ecg_c - ecg_b).cwiseAbs().maxCoeff(), 1e-4 * peak);
    const auto act_a = a.read_vector<double>(theirs + "/activation_ms", nodes);
    const auto act_b = b.read_vector<double>(mine + "/activation_ms", nodes);
    const auto act_c = c.read_vector<double>(mine + "/activation_ms", nodes);
    long activated = 0;
    for (long i = 0; i < nodes; ++i) {
      const double ta = act_a[static_cast<size_t>(i)], tb = act_b[static_cast<size_t>(i)], tc = act_c[static_cast<size_t>(i)];
      ASSERT_EQ(std::isnan(ta), std::isnan(tb)) << "node " << i;
      ASSERT_EQ(std::isnan(tc), std::isnan(tb)) << "node " << i;
      if (std::isnan(tb)) continue;
      ++activated;
      EXPECT_EQ(ta, tb) << "node " << i;
      EXPECT_NEAR(tc, tb, 0.01) << "node " << i;
    }
    EXPECT_GT(activated, 0);
  }
}

TEST_F(CliForward, ResultsFlowOnAsThetaAndHealthyNeedsNoFile) {
  // Reference: the θ the first run was given. --healthy puts θ = 0.15 first; a simulation file's
  // fields are read back as θ (every field, in order), as is a synthesised measurement's truth.
  const std::string first = dir + "/first.h5";
  ASSERT_EQ(run_cardiobo(simulate("--healthy --infarct \"segments=7,8\" -o " + first)).exit_code, 0);
  const Geometry geometry = read_geometry(heart);
  const HeartIdentity identity = heart_identity(geometry.heart);
  const MatrixRM given = read_theta(first, identity);
  ASSERT_EQ(given.cols(), 2);
  EXPECT_TRUE((given.col(0).array() == kHealthyTheta).all());
  EXPECT_EQ(Eigen::VectorXd(given.col(1)), infarct_theta(geometry.heart, "segments=7,8"));

  const std::string again = dir + "/again.h5";
  const auto rerun = run_cardiobo(simulate("--theta " + first + " -o " + again));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.output;
  EXPECT_EQ(read_theta(again, identity), given);

  const std::string measured = dir + "/measured.h5";
  const auto synth = run_cardiobo("synth -q " + heart + " --set time.duration_ms=60 --theta " + first + " -o " + measured);
  EXPECT_NE(synth.exit_code, 0) << "synth takes one field";
  const std::string one = theta_file("one.h5", MatrixRM(given.col(1)));
  ASSERT_EQ(run_cardiobo("synth -q " + heart + " --set time.duration_ms=60 --theta " + one + " -o " + measured).exit_code, 0);
  EXPECT_EQ(read_theta(measured, identity), MatrixRM(given.col(1)));
  const HeartIdentity other{identity.nodes, identity.checksum ^ 1U};
  EXPECT_THROW(read_theta(measured, other), FileError);
}

TEST_F(CliForward, TwoRunsWritingTheSameOutputBothSucceed) {
  // Each run writes a temporary of its own; the last rename wins and leaves a whole file.
  const std::string out = dir + "/shared.h5";
  const std::string one = test::cardiobo_executable() + " " + simulate("--healthy -o " + out);
  const auto run = test::run_command("sh -c '" + one + " & a=$!; " + one + " & b=$!; wait $a; x=$?; wait $b; " +
                                     "echo codes $x $?'");
  EXPECT_NE(run.output.find("codes 0 0"), std::string::npos) << run.output;
  EXPECT_TRUE((read_theta(out, heart_identity(read_geometry(heart).heart)).array() == kHealthyTheta).all());
  EXPECT_FALSE(test::temporary_left(out));
}

TEST_F(CliForward, CalibrationFitsTheDiffusionCoefficients) {
  // Reference: the config's first guess (2.4 mm²/ms along fibres, 0.6 across; embedded
  // simulation.yaml). The calibrated values differ from it by far more than rounding: at this
  // heart's h ≈ 6.5 mm a front does not even propagate across the fibres at 0.6 mm²/ms.
  const std::string h = dir + "/calibrated.h5";
  fs::copy_file(test::shared_prepared_heart().geometry, h);
  const auto run = run_cardiobo("prepare " + h);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("calibrated at h ="), std::string::npos) << run.output;
  const h5::File file = h5::File::open_read(h);
  EXPECT_EQ(file.attribute_int("/operators", "calibrated"), 1);
  const double longitudinal = file.attribute_double("/operators", "diffusion_longitudinal_mm2_per_ms");
  const double transverse = file.attribute_double("/operators", "diffusion_transverse_mm2_per_ms");
  EXPECT_TRUE(std::isfinite(longitudinal) && longitudinal > 0.0) << longitudinal;
  EXPECT_TRUE(std::isfinite(transverse) && transverse > 0.0) << transverse;
  EXPECT_GT(std::abs(longitudinal - 2.4), 1e-3) << longitudinal;
  EXPECT_GT(std::abs(transverse - 0.6), 1e-3) << transverse;
  // Faster along fibres than across them (0.6 vs 0.3 m/s) needs the larger coefficient along.
  EXPECT_GT(longitudinal, transverse);
  // The geometry is untouched by a calibrated prepare too.
  EXPECT_EQ(read_geometry(h).heart.nodes, read_geometry(test::shared_prepared_heart().geometry).heart.nodes);
  // The uncalibrated heart stores the config's values as given.
  const h5::File plain = h5::File::open_read(heart);
  EXPECT_EQ(plain.attribute_int("/operators", "calibrated"), 0);
  EXPECT_EQ(plain.attribute_double("/operators", "diffusion_longitudinal_mm2_per_ms"), 2.4);
  EXPECT_EQ(plain.attribute_double("/operators", "diffusion_transverse_mm2_per_ms"), 0.6);
}

// ---------------------------------------------------------------------------------------------
// Bad θ

TEST_F(CliForward, ThetaOfTheWrongShapeNamesFileAndDataset) {
  const std::string out = dir + "/S.h5";
  const std::string short_theta = theta_file("short.h5", MatrixRM::Constant(nodes - 1, 1, kHealthyTheta));
  test::expect_clean_failure(simulate("--theta " + short_theta + " -o " + out),
                         {short_theta + ": /theta: shape 1×" + std::to_string(nodes - 1), std::to_string(nodes)}, out);
  // 1-D of N−1 and 3-D, written by hand.
  const std::string flat = dir + "/flat.h5";
  {
    h5::File file = h5::File::create(flat);
    h5::write_meta(file, kThetaSchema, 1, "", 0);
    file.write("/theta", std::vector<double>(static_cast<size_t>(nodes - 1), kHealthyTheta));
  }
  test::expect_clean_failure(simulate("--theta " + flat + " -o " + out), {flat + ": /theta: shape " + std::to_string(nodes - 1)}, out);
  const std::string cube = dir + "/cube.h5";
  {
    h5::File file = h5::File::create(cube);
    h5::write_meta(file, kThetaSchema, 1, "", 0);
    const std::vector<double> values(static_cast<size_t>(2 * nodes), kHealthyTheta);
    file.write("/theta", values.data(), {1, 2, static_cast<std::uint64_t>(nodes)});
  }
  test::expect_clean_failure(simulate("--theta " + cube + " -o " + out), {cube + ": /theta: shape 1×2×"}, out);
  const std::string empty = dir + "/empty.h5";
  {
    h5::File file = h5::File::create(empty);
    h5::write_meta(file, kThetaSchema, 1, "", 0);
  }
  test::expect_clean_failure(simulate("--theta " + empty + " -o " + out), {empty, "/theta"}, out);
}

TEST_F(CliForward, ThetaOutOfRangeOrNotFiniteNamesFileFieldAndNode) {
  // Node 17 of field 1: an index that neither the first node nor the first field would hide.
  const std::string out = dir + "/S.h5";
  MatrixRM theta = MatrixRM::Constant(nodes, 2, kHealthyTheta);
  theta(17, 1) = 1.5;
  const std::string high = theta_file("high.h5", theta);
  test::expect_clean_failure(simulate("--theta " + high + " -o " + out), {high + ":", "field 1 at node 17", "outside [0, 1]"}, out);
  theta(17, 1) = -0.01;
  const std::string low = theta_file("low.h5", theta);
  test::expect_clean_failure(simulate("--theta " + low + " -o " + out), {low + ":", "outside [0, 1]"}, out);
  theta(17, 1) = std::numeric_limits<double>::quiet_NaN();
  const std::string nan = theta_file("nan.h5", theta);
  test::expect_clean_failure(simulate("--theta " + nan + " -o " + out), {nan + ":", "field 1 at node 17", "not finite"}, out);
  theta(17, 1) = std::numeric_limits<double>::infinity();
  const std::string inf = theta_file("inf.h5", theta);
  test::expect_clean_failure(simulate("--theta " + inf + " -o " + out), {inf + ":", "not finite"}, out);
}

TEST_F(CliForward, ThetaFileMissingOrOfAnotherSchema) {
  const std::string out = dir + "/S.h5";
  test::expect_clean_failure(simulate("--theta " + dir + "/missing.h5 -o " + out), {dir + "/missing.h5: no such file"}, out);
  write_file(dir + "/text.h5", "0.15 0.15 0.15\n");
  test::expect_clean_failure(simulate("--theta " + dir + "/text.h5 -o " + out), {dir + "/text.h5: not an HDF5 file"}, out);
  test::expect_clean_failure(simulate("--theta " + heart + " -o " + out),
                         {heart + ": /meta/schema: is 'cardiobo.heart'; θ is read from a cardiobo.theta"}, out);
}

TEST_F(CliForward, EitherThetaOrInfarct) {
  const std::string out = dir + "/S.h5";
  const std::string thetas = theta_file("theta.h5", MatrixRM::Constant(nodes, 1, kHealthyTheta));
  test::expect_clean_failure(simulate("--theta " + thetas + " --infarct \"segments=7\" -o " + out), {"either --theta"}, out);
  test::expect_clean_failure(simulate("-o " + out), {"either --theta"}, out);
}

TEST_F(CliForward, MalformedInfarctNamesTheSpecification) {
  const std::string out = dir + "/S.h5";
  test::expect_clean_failure(simulate("--infarct \"segments=99\" -o " + out), {"--infarct \"segments=99\"", "segment 99"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=0\" -o " + out), {"--infarct \"segments=0\"", "1–18"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7.5\" -o " + out), {"--infarct", "segment 7.5"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7,x\" -o " + out), {"--infarct", "'x' is not a number"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7 theta=abc\" -o " + out), {"--infarct", "'abc' is not a number"}, out);
  test::expect_clean_failure(simulate("--infarct \"theta=0.5\" -o " + out), {"--infarct \"theta=0.5\"", "no segments"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7 theta=1.5\" -o " + out), {"--infarct", "[0, 1]"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7 colour=red\" -o " + out), {"--infarct", "unknown key 'colour'"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7 layer=mid\" -o " + out), {"--infarct", "layer"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7 theta=nan\" -o " + out), {"--infarct", "'nan' is not a number"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=nan\" -o " + out), {"--infarct", "'nan' is not a number"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7 healthy=inf\" -o " + out), {"--infarct", "'inf' is not a number"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments 7\" -o " + out), {"--infarct", "expected key=value"}, out);
  // The second of two fields is named, not the first.
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --infarct \"segments=42\" -o " + out), {"--infarct \"segments=42\""},
                         out);
}

// ---------------------------------------------------------------------------------------------
// Bad heart files

TEST_F(CliForward, SimulateNeedsAPreparedHeart) {
  const std::string out = dir + "/S.h5";
  const std::string unprepared = test::shared_prepared_heart().geometry;
  test::expect_clean_failure("simulate -q " + unprepared + " --duration 60 --infarct \"segments=7\" -o " + out,
                         {unprepared + ": /operators: missing; run `cardiobo prepare"}, out);
  test::expect_clean_failure("simulate -q " + dir + "/none.h5 --infarct \"segments=7\" -o " + out, {dir + "/none.h5: no such file"},
                         out);
  // A simulation file or a θ file given as the heart.
  const std::string thetas = theta_file("theta.h5", MatrixRM::Constant(nodes, 1, kHealthyTheta));
  test::expect_clean_failure("simulate -q " + thetas + " --infarct \"segments=7\" -o " + out,
                         {thetas + ": /meta/schema: is 'cardiobo.theta', expected 'cardiobo.heart'"}, out);
}

TEST_F(CliForward, DamagedOperatorsAreNamed) {
  const std::string out = dir + "/S.h5";
  const std::string damaged = copy_of_heart();
  {
    h5::File file = h5::File::open_write(damaged);
    auto data = file.read_vector<double>("/operators/diffusion/data", -1);
    data[5] = std::numeric_limits<double>::quiet_NaN();
    file.write("/operators/diffusion/data", data);
  }
  test::expect_clean_failure("simulate -q " + damaged + " --infarct \"segments=7\" -o " + out,
                         {damaged + ": /operators/diffusion/data: entry 5 is not finite"}, out);
  const std::string bad_index = copy_of_heart("bad_index.h5");
  {
    h5::File file = h5::File::open_write(bad_index);
    auto indices = file.read_vector<std::int32_t>("/operators/stiffness/indices", -1);
    indices[3] = static_cast<std::int32_t>(nodes + 7);
    file.write("/operators/stiffness/indices", indices);
  }
  test::expect_clean_failure("simulate -q " + bad_index + " --infarct \"segments=7\" -o " + out,
                         {bad_index + ": /operators/stiffness/indices: column " + std::to_string(nodes + 7) + " out of range"}, out);
}

TEST_F(CliForward, PrepareOnFilesThatAreNotHearts) {
  write_file(dir + "/text.h5", "not hdf5\n");
  test::expect_clean_failure("prepare -q " + dir + "/text.h5" + kNoCalibration, {dir + "/text.h5: not an HDF5 file"});
  EXPECT_TRUE(unchanged(dir + "/text.h5", "not hdf5\n")) << dir + "/text.h5" << " was changed";
  EXPECT_FALSE(test::temporary_left(dir + "/text.h5"));
  test::expect_clean_failure("prepare -q " + dir + "/missing.h5" + kNoCalibration, {dir + "/missing.h5: no such file"},
                         dir + "/missing.h5");
  const std::string thetas = theta_file("theta.h5", MatrixRM::Constant(nodes, 1, kHealthyTheta));
  const std::string theta_bytes = test::file_bytes(thetas);
  test::expect_clean_failure("prepare -q " + thetas + kNoCalibration,
                         {thetas + ": /meta/schema: is 'cardiobo.theta', expected 'cardiobo.heart'"});
  EXPECT_TRUE(unchanged(thetas, theta_bytes)) << thetas << " was changed";
  EXPECT_FALSE(test::temporary_left(thetas));
  const std::string sim = dir + "/S.h5";
  ASSERT_EQ(run_cardiobo(simulate("--infarct \"segments=7\" -o " + sim)).exit_code, 0);
  const std::string sim_bytes = test::file_bytes(sim);
  test::expect_clean_failure("prepare -q " + sim + kNoCalibration,
                         {sim + ": /meta/schema: is 'cardiobo.simulation', expected 'cardiobo.heart'"});
  EXPECT_TRUE(unchanged(sim, sim_bytes)) << sim << " was changed";
}

// ---------------------------------------------------------------------------------------------
// Bad configuration and options

TEST_F(CliForward, UnstableTimeStepNamesTheKeyAndTheLimit) {
  // The stable explicit step of this heart is 2/ρ(A) ≈ 0.5 ms: 5 ms passes the key's range
  // [0, 10] and fails the stability check; 50 ms fails the range check first.
  const std::string out = dir + "/S.h5";
  const double stable_ms = h5::File::open_read(heart).attribute_double("/operators", "stable_dt_ms");
  ASSERT_LT(stable_ms, 5.0);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --dt 5 -o " + out), {"time.dt_ms", "stability limit"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --dt 50 -o " + out), {"time.dt_ms", "out of range"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set time.dt_ms=5 -o " + out), {"time.dt_ms", "stability limit"}, out);
}

TEST_F(CliForward, StimulusSiteWithoutNodesIsNamed) {
  const std::string out = dir + "/S.h5";
  test::expect_clean_failure(
      simulate("--infarct \"segments=7\" --set 'stimulus.sites=[{segments: [18], layer: epi, radius_mm: 0.001}]' -o " + out),
      {"stimulus.sites[0]", "selects no node"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set 'stimulus.sites=[{nodes: [0, 1]}, {nodes: [3, " +
                                  std::to_string(nodes) + "]}]' -o " + out),
                         {"stimulus.sites[1].nodes: node " + std::to_string(nodes) + " does not exist"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set 'stimulus.sites=[{segments: [3], nodes: [1]}]' -o " + out),
                         {"stimulus.sites", "either segments or nodes"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set 'stimulus.sites=[]' -o " + out), {"stimulus.sites"}, out);
}

TEST_F(CliForward, UnknownKeysAndMismatchedModelAreNamed) {
  const std::string out = dir + "/S.h5";
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set model.kk=3 -o " + out), {"model.kk: unknown key"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set time.durration_ms=3 -o " + out), {"time.durration_ms: unknown key"},
                         out);
  // ms_per_unit is baked into the stored operators: a different value must be refused.
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --set model.ms_per_unit=10 -o " + out),
                         {"model.ms_per_unit", "prepare again"}, out);
  test::expect_clean_failure("simulate -q " + heart + " --infarct \"segments=7\" --duration 0.5 -o " + out, {"time.duration_ms"}, out);
  test::expect_clean_failure(simulate("--infarct \"segments=7\" -o " + dir + "/no/such/folder/S.h5"),
                         {"no/such/folder", "does not exist"}, dir + "/no/such/folder/S.h5");
  const std::string h = copy_of_heart();
  const std::string bytes = test::file_bytes(h);
  test::expect_clean_failure("prepare -q " + h + " --set conductivity.calibrat=false", {"conductivity.calibrat: unknown key"});
  test::expect_clean_failure("prepare -q " + h + " --set meshfree.support_factor=0.5", {"meshfree.support_factor", "out of range"});
  EXPECT_TRUE(unchanged(h, bytes)) << h << " was changed";
}

TEST_F(CliForward, PrecisionAndDeviceOptions) {
  const std::string out = dir + "/S.h5";
  // CLI11 rejects the value while parsing (its own message, not a cardiobo error line).
  const auto precision = run_cardiobo(simulate("--infarct \"segments=7\" --precision float16 -o " + out));
  EXPECT_NE(precision.exit_code, 0) << precision.output;
  EXPECT_NE(precision.output.find("--precision"), std::string::npos) << precision.output;
  EXPECT_NE(precision.output.find("float16"), std::string::npos) << precision.output;
  EXPECT_FALSE(fs::exists(out));
  if (!built_with_cuda()) {
    test::expect_clean_failure(simulate("--infarct \"segments=7\" --device cuda -o " + out), {"--device cuda", "built without CUDA"}, out);
    test::expect_clean_failure("prepare -q " + copy_of_heart() + " --device cuda", {"--device cuda", "built without CUDA"});
  } else if (cuda_device_count() == 0) {
    test::expect_clean_failure(simulate("--infarct \"segments=7\" --device cuda -o " + out), {"--device cuda", "no CUDA device"}, out);
  } else {
    // The CUDA ensemble simulator does not exist yet: a clean one-line refusal that says so.
    test::expect_clean_failure(simulate("--infarct \"segments=7\" --device cuda -o " + out), {"--device cuda"}, out);
  }
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --device tpu -o " + out), {"--device: unknown device 'tpu'"}, out);
}

// ---------------------------------------------------------------------------------------------
// Existing files survive failed runs

TEST_F(CliForward, FailedSimulateLeavesAnExistingOutputUnchanged) {
  const std::string out = dir + "/S.h5";
  ASSERT_EQ(run_cardiobo(simulate("--infarct \"segments=7\" -o " + out)).exit_code, 0);
  const std::string bytes = test::file_bytes(out), xdmf = test::file_bytes(dir + "/S.xdmf");
  ASSERT_FALSE(bytes.empty());
  MatrixRM theta = MatrixRM::Constant(nodes, 1, kHealthyTheta);
  theta(3, 0) = 1.5;
  const std::string bad = theta_file("bad.h5", theta);
  test::expect_clean_failure(simulate("--theta " + bad + " -o " + out), {"outside [0, 1]"});
  test::expect_clean_failure(simulate("--infarct \"segments=7\" --dt 5 -o " + out), {"stability limit"});
  // A failure late in the run, after the stepping has started: a stiff reaction (k = 100) under
  // forward Euler (no sub-steps) at a step just inside the diffusion limit overflows within a few ms.
  test::expect_clean_failure(
      simulate("--infarct \"segments=7\" --dt 0.49 --set model.k=100 --set time.reaction_substeps=1 -o " + out),
                         {"became non-finite", "reduce the time step"});
  EXPECT_TRUE(unchanged(out, bytes)) << out << " was changed";
  EXPECT_TRUE(unchanged(dir + "/S.xdmf", xdmf)) << dir + "/S.xdmf" << " was changed";
  EXPECT_FALSE(test::temporary_left(out));
  // A non-HDF5 file in the output's place is also left alone.
  write_file(dir + "/notes.h5", "previous result");
  test::expect_clean_failure(simulate("--theta " + bad + " -o " + dir + "/notes.h5"), {"outside [0, 1]"});
  EXPECT_TRUE(unchanged(dir + "/notes.h5", "previous result")) << dir + "/notes.h5" << " was changed";
  EXPECT_FALSE(test::temporary_left(dir + "/notes.h5"));
}

TEST_F(CliForward, FailedPrepareLeavesTheHeartFileUnchanged) {
  // Both an unprepared heart and a prepared one (whose /operators a failed re-prepare must keep).
  for (const std::string& source : {test::shared_prepared_heart().geometry, heart}) {
    SCOPED_TRACE(source);
    const std::string h = dir + "/h.h5";
    fs::copy_file(source, h, fs::copy_options::overwrite_existing);
    const std::string bytes = test::file_bytes(h);
    test::expect_clean_failure("prepare -q " + h + " --set model.kk=3", {"model.kk: unknown key"});
    test::expect_clean_failure("prepare -q " + h + " --set 'stimulus.sites=[{nodes: [1], segments: [2]}]'", {"stimulus.sites"});
    test::expect_clean_failure("prepare -q " + h + " --device frobnicator", {"--device"});
    EXPECT_TRUE(unchanged(h, bytes)) << h << " was changed";
    EXPECT_FALSE(test::temporary_left(h));
  }
  // A heart whose geometry is damaged is refused before anything is written.
  const std::string h = dir + "/broken.h5";
  fs::copy_file(test::shared_prepared_heart().geometry, h, fs::copy_options::overwrite_existing);
  {
    h5::File file = h5::File::open_write(h);
    auto nodes_xyz = file.read_matrix<double>("/heart/nodes", -1, 3);
    nodes_xyz(4, 2) = std::numeric_limits<double>::quiet_NaN();
    file.write_matrix("/heart/nodes", nodes_xyz);
  }
  const std::string bytes = test::file_bytes(h);
  test::expect_clean_failure("prepare -q " + h + kNoCalibration, {h + ": /heart/nodes", "not finite"});
  EXPECT_TRUE(unchanged(h, bytes)) << h << " was changed";
  EXPECT_FALSE(test::temporary_left(h));
}

// Library bugs found while writing this file (see the report): enable once fixed.
TEST_F(CliForward, OutputThatIsTheHeartFileIsRefused) {
  // `simulate H.h5 -o H.h5` currently replaces the prepared heart by the simulation file.
  const std::string h = copy_of_heart();
  const std::string bytes = test::file_bytes(h);
  test::expect_clean_failure("simulate -q " + h + " --duration 60 --infarct \"segments=7\" -o " + h, {h});
  EXPECT_TRUE(unchanged(h, bytes)) << h << " was changed";
}

TEST_F(CliForward, MissingOutputFolderIsFoundBeforeSimulating) {
  // The output folder is only checked when the result is written, after the whole simulation.
  const auto run = run_cardiobo("simulate " + heart + " --duration 60 --infarct \"segments=7\" -o " + dir + "/no/S.h5");
  EXPECT_NE(run.exit_code, 0);
  EXPECT_EQ(run.output.find("simulating"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace cardiobo
