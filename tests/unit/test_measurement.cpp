// The ECG measurement file and the measurement noise. Reference: the definition of the SNR
// (σ² = mean(Y²)/10^(SNR/10)) and the file's own schema.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "cardiobo/forward/measurement.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

MatrixRM smooth_ecg(long samples, long leads) {
  MatrixRM ecg(samples, leads);
  for (long s = 0; s < samples; ++s) {
    for (long l = 0; l < leads; ++l) ecg(s, l) = std::sin(0.05 * s * (1 + l % 7)) * (0.5 + 0.01 * l);
  }
  return ecg;
}

TEST(MeasurementNoise, HasTheRequestedSignalToNoiseRatio) {
  const MatrixRM clean = smooth_ecg(400, 120);
  for (double snr : {10.0, 20.0, 30.0}) {
    MatrixRM noisy = clean;
    const double sigma = add_measurement_noise(noisy, snr, 7);
    const double signal_power = clean.squaredNorm() / static_cast<double>(clean.size());
    EXPECT_NEAR(sigma * sigma, signal_power / std::pow(10.0, snr / 10.0), 1e-12 * signal_power);
    const double noise_power = (noisy - clean).squaredNorm() / static_cast<double>(clean.size());
    // 48 000 draws: the sample variance is within 5 × √(2/n) = 3.2% of σ² (0.14 dB).
    EXPECT_NEAR(10.0 * std::log10(signal_power / noise_power), snr, 0.14) << "SNR " << snr;
    EXPECT_NEAR((noisy - clean).mean(), 0.0, 5.0 * sigma / std::sqrt(static_cast<double>(clean.size())));
  }
}

TEST(MeasurementNoise, IsDeterministicPerSeed) {
  MatrixRM a = smooth_ecg(50, 12), b = a, c = a;
  add_measurement_noise(a, 20.0, 3);
  add_measurement_noise(b, 20.0, 3);
  add_measurement_noise(c, 20.0, 4);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

Measurement example() {
  Measurement m;
  m.ecg = smooth_ecg(30, 4);
  for (long s = 0; s < 30; ++s) m.times_ms.push_back(static_cast<double>(s));
  m.electrode_names = {"A01", "A02", "RA", "LA"};
  m.heart = HeartIdentity{5, 0x1234abcdULL};
  m.snr_db = 20.0;
  m.truth_theta = Eigen::VectorXd::LinSpaced(5, 0.15, 0.5);
  return m;
}

TEST(MeasurementFile, RoundTripsEveryField) {
  const std::string path = test::scratch_dir() + "/m.h5";
  const Measurement m = example();
  write_measurement(path, m, "", 1);
  const Measurement r = read_measurement(path);
  EXPECT_EQ(r.ecg, m.ecg);
  EXPECT_EQ(r.times_ms, m.times_ms);
  EXPECT_EQ(r.electrode_names, m.electrode_names);
  EXPECT_EQ(r.heart, m.heart);
  ASSERT_TRUE(r.snr_db && r.truth_theta);
  EXPECT_EQ(*r.snr_db, 20.0);
  EXPECT_EQ(*r.truth_theta, *m.truth_theta);
}

TEST(MeasurementFile, RefusesNonFiniteSamplesNamingTheDataset) {
  const std::string path = test::scratch_dir() + "/nan.h5";
  Measurement m = example();
  m.ecg(3, 2) = std::numeric_limits<double>::quiet_NaN();
  write_measurement(path, m, "", 1);
  try {
    read_measurement(path);
    FAIL() << "a NaN sample was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": /ecg: sample 3, lead 2 is not finite"), std::string::npos) << e.what();
  }
}

TEST(MeasurementFile, RefusesMismatchedNamesAndTimes) {
  const std::string dir = test::scratch_dir();
  Measurement names = example();
  names.electrode_names.pop_back();
  write_measurement(dir + "/names.h5", names, "", 1);
  EXPECT_THROW(read_measurement(dir + "/names.h5"), FileError);
  Measurement times = example();
  times.times_ms[4] = times.times_ms[3];
  write_measurement(dir + "/times.h5", times, "", 1);
  EXPECT_THROW(read_measurement(dir + "/times.h5"), FileError);
}

}  // namespace
}  // namespace cardiobo
