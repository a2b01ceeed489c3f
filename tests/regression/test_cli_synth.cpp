// `cardiobo synth` end to end on the shared small heart. Reference: `cardiobo simulate` of the
// same infarct (the clean ECG) and the definition of the SNR (σ² = mean(Y²)/10^(SNR/10)).

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/infarct.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::run_cardiobo;

constexpr const char* kShort = " --set time.duration_ms=80";
constexpr const char* kInfarct = " --infarct \"segments=7,8 theta=0.5\"";

class CliSynth : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(test::shared_prepared_heart().ok) << test::shared_prepared_heart().log;
    heart = test::shared_prepared_heart().prepared;
    dir = test::scratch_dir();
  }
  std::string heart, dir;
};

TEST_F(CliSynth, NoisyEcgOfThePlantedInfarctAtTheRequestedSnr) {
  const std::string measured = dir + "/measured.h5", clean = dir + "/clean.h5";
  auto run = run_cardiobo("synth -q " + heart + kInfarct + kShort + " --snr-db 20 --seed 5 -o " + measured);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  run = run_cardiobo("simulate -q " + heart + kInfarct + " --duration 80 -o " + clean);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const Measurement m = read_measurement(measured);
  const MatrixRM y = h5::File::open_read(clean).read_matrix<double>("/fields/0/ecg", m.ecg.rows(), m.ecg.cols());
  const double signal = y.squaredNorm() / static_cast<double>(y.size());
  const double noise = (m.ecg - y).squaredNorm() / static_cast<double>(y.size());
  // 81 × 120 draws: the sample variance lies within 5√(2/n) = 7% of σ² (0.3 dB).
  EXPECT_NEAR(10.0 * std::log10(signal / noise), 20.0, 0.3);
  const Geometry geometry = read_geometry(heart);
  EXPECT_EQ(m.heart, heart_identity(geometry.heart));
  EXPECT_EQ(m.electrode_names, geometry.electrodes.names);
  ASSERT_TRUE(m.truth_theta);
  EXPECT_EQ(*m.truth_theta, infarct_theta(geometry.heart, "segments=7,8 theta=0.5"));
  ASSERT_EQ(m.times_ms.size(), 81u);
  EXPECT_DOUBLE_EQ(m.times_ms[80], 80.0);
}

TEST_F(CliSynth, SameSeedSameNoiseOtherSeedOtherNoise) {
  const std::string a = dir + "/a.h5", b = dir + "/b.h5", c = dir + "/c.h5";
  for (const auto& [path, seed] : {std::pair{a, 1}, std::pair{b, 1}, std::pair{c, 2}}) {
    const auto run = run_cardiobo("synth -q " + heart + kInfarct + kShort + " --seed " + std::to_string(seed) + " -o " + path);
    ASSERT_EQ(run.exit_code, 0) << run.output;
  }
  EXPECT_EQ(read_measurement(a).ecg, read_measurement(b).ecg);
  EXPECT_NE(read_measurement(a).ecg, read_measurement(c).ecg);
}

TEST_F(CliSynth, BadInputFailsCleanly) {
  const std::string out = dir + "/out.h5";
  test::expect_clean_failure("synth " + heart + kShort + " -o " + out, {"--theta", "--infarct"}, out);
  test::expect_clean_failure("synth " + heart + " --infarct \"segments=99\"" + kShort + " -o " + out, {"segments"}, out);
  test::expect_clean_failure("synth " + heart + kInfarct + kShort + " -o " + dir + "/missing/out.h5", {"missing"});
  test::expect_clean_failure("synth " + test::shared_prepared_heart().geometry + kInfarct + kShort + " -o " + out,
                             {"/operators"}, out);

  // An output that is the heart, by its name or through a link, is refused and the heart kept.
  const std::string copy = dir + "/heart.h5", link = dir + "/link.h5";
  std::filesystem::copy_file(heart, copy, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::remove(link);
  std::filesystem::create_symlink(copy, link);
  const std::string before = test::file_bytes(copy);
  test::expect_clean_failure("synth " + copy + kInfarct + kShort + " -o " + copy, {copy + ": is an input of this run"});
  test::expect_clean_failure("synth " + copy + kInfarct + kShort + " -o " + link, {link + ": is " + copy + ", an input"});
  EXPECT_TRUE(test::file_bytes(copy) == before) << "the heart was changed";
}

}  // namespace
}  // namespace cardiobo
