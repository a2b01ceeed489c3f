// A recorded ECG onto the model's electrodes and sampling (ecg_import.hpp), against the
// closed forms: linear interpolation of a ramp, the frequency response of the triangle
// average, re-referencing of raw potentials, and 12-lead differences.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "cardiobo/forward/ecg_import.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/heart_identity.hpp"

namespace cardiobo {
namespace {

std::vector<double> uniform(long count, double first, double step) {
  std::vector<double> t(static_cast<size_t>(count));
  for (long k = 0; k < count; ++k) t[static_cast<size_t>(k)] = first + step * static_cast<double>(k);
  return t;
}

EcgRecording recording_of(std::vector<double> times, std::vector<std::string> names,
                          const std::function<double(double, long)>& value) {
  EcgRecording r;
  r.source = "rec.csv";
  r.times_ms = std::move(times);
  r.names = std::move(names);
  r.values.resize(static_cast<long>(r.times_ms.size()), static_cast<long>(r.names.size()));
  for (long s = 0; s < r.values.rows(); ++s) {
    for (long c = 0; c < r.values.cols(); ++c) r.values(s, c) = value(r.times_ms[static_cast<size_t>(s)], c);
  }
  return r;
}

/// Five electrodes and a 12-lead map that uses only the first three (rows are differences).
Geometry small_geometry() {
  Geometry g;
  g.heart.nodes = Points::Random(7, 3);
  g.electrodes.names = {"RA", "LA", "LL", "A01", "A02"};
  g.electrodes.positions = Points::Zero(5, 3);
  g.leads12.lead_names = {"I", "II", "III", "aVR", "aVL", "aVF", "V1", "V2", "V3", "V4", "V5", "V6"};
  g.leads12.matrix = MatrixRM::Zero(12, 5);
  g.leads12.matrix.row(0) << -1, 1, 0, 0, 0;   // I = LA − RA
  g.leads12.matrix.row(1) << -1, 0, 1, 0, 0;   // II = LL − RA
  g.leads12.matrix.row(2) << 0, -1, 1, 0, 0;   // III = LL − LA
  g.leads12.matrix.row(3) << 1, -0.5, -0.5, 0, 0;
  return g;
}

TEST(EcgResample, IsLinearInterpolationWhereTheRecordingIsCoarser) {
  // A 4 ms recording of a + b·t read at 1 ms from 3 ms on: linear interpolation is exact on a ramp.
  const EcgRecording r = recording_of(uniform(30, 0.0, 4.0), {"x", "y"},
                                      [](double t, long c) { return c == 0 ? 2.0 + 0.5 * t : -1.0 - 0.25 * t; });
  const std::vector<double> model = uniform(100, 0.0, 1.0);
  const MatrixRM out = resample_recording(r, model, 3.0);
  for (long k = 0; k < out.rows(); ++k) {
    const double t = 3.0 + model[static_cast<size_t>(k)];
    EXPECT_NEAR(out(k, 0), 2.0 + 0.5 * t, 1e-12 * (2.0 + 0.5 * t)) << k;
    EXPECT_NEAR(out(k, 1), -1.0 - 0.25 * t, 1e-12 * (1.0 + 0.25 * t)) << k;
  }
}

TEST(EcgResample, AveragesAFinerRecordingWithTheTriangleFilterItsResponseSays) {
  // A 4 kHz recording of sin(ωt) read every 1 ms: each output is the triangle-weighted mean over
  // ±1 ms, whose gain for a sinusoid is Σ w_j cos(ω j h) / Σ w_j (h = 0.25 ms, w_j = 1 − |j|h/Δ).
  const double h = 0.25, delta = 1.0;
  for (double hz : {5.0, 40.0, 200.0}) {
    SCOPED_TRACE(hz);
    const double omega = 2.0 * M_PI * hz / 1000.0;
    const EcgRecording r = recording_of(uniform(2001, 0.0, h), {"x"}, [&](double t, long) { return std::sin(omega * t); });
    double numerator = 0.0, denominator = 0.0;
    for (int j = -3; j <= 3; ++j) {
      const double w = 1.0 - std::abs(j) * h / delta;
      numerator += w * std::cos(omega * j * h);
      denominator += w;
    }
    const double gain = numerator / denominator;
    const std::vector<double> model = uniform(400, 0.0, 1.0);
    const MatrixRM out = resample_recording(r, model, 10.0);
    for (long k = 0; k < out.rows(); ++k) {
      EXPECT_NEAR(out(k, 0), gain * std::sin(omega * (10.0 + model[static_cast<size_t>(k)])), 1e-12) << k;
    }
    if (hz == 5.0) EXPECT_GT(gain, 1.0 - 1e-3);  // the QRS band passes
  }
}

TEST(EcgResample, RefusesAWindowTheRecordingDoesNotCover) {
  const EcgRecording r = recording_of(uniform(101, 0.0, 1.0), {"x"}, [](double, long) { return 0.0; });
  EXPECT_NO_THROW(resample_recording(r, uniform(51, 0.0, 1.0), 50.0));
  try {
    resample_recording(r, uniform(51, 0.0, 1.0), 60.0);
    FAIL() << "a window past the recording's end was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("rec.csv: the recording covers 0–100 ms"), std::string::npos) << e.what();
  }
}

TEST(RestrictTransfer, EqualsTheRawPotentialsReReferencedToTheKeptElectrodes) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  MatrixRM raw(9, 6);
  for (long k = 0; k < raw.size(); ++k) raw.data()[k] = normal(rng);
  MatrixRM averaged = raw;
  averaged.rowwise() -= raw.colwise().mean();
  const std::vector<long> kept = {7, 2, 4, 0};
  MatrixRM expected(4, 6);
  for (size_t r = 0; r < kept.size(); ++r) expected.row(static_cast<long>(r)) = raw.row(kept[r]);
  expected.rowwise() -= expected.colwise().mean().eval();
  EXPECT_LE((restrict_transfer(averaged, kept) - expected).cwiseAbs().maxCoeff(), 1e-14);
  const std::vector<long> all = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(restrict_transfer(averaged, all), averaged);  // bit for bit
}

TEST(MeasuredElectrodes, NamesAnUnknownOrRepeatedLead) {
  const std::vector<std::string> torso = {"RA", "LA", "LL", "A01"};
  EXPECT_EQ(measured_electrodes({"A01", "RA"}, torso, "m.h5"), (std::vector<long>{3, 0}));
  try {
    measured_electrodes({"RA", "V9"}, torso, "m.h5");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.h5: /electrode_names: 'V9' is not an electrode"), std::string::npos);
  }
  EXPECT_THROW(measured_electrodes({"RA", "RA"}, torso, "m.h5"), InputError);
}

TEST(ImportRecording, KeepsTheTorsosOrderInMillivoltsReferencedToTheKeptLeads) {
  // Columns shuffled, in µV, one excluded, one with a missing sample, one extra electrode;
  // reference: the raw values of the kept columns, ×1e-3, minus their mean at each instant.
  const Geometry g = small_geometry();
  const std::vector<std::string> names = {"A02", "LL", "RA", "A01", "LA"};
  auto raw = [](double t, long c) { return 1000.0 * (c + 1) + 37.0 * c * t; };
  EcgRecording r = recording_of(uniform(21, 0.0, 1.0), names, raw);
  r.values(4, 3) = std::numeric_limits<double>::quiet_NaN();  // A01
  EcgImportOptions options;
  options.millivolts_per_unit = 1e-3;
  options.excluded = {"A02"};
  EcgImportReport report;
  const Measurement m = import_recording(r, g, uniform(11, 0.0, 1.0), options, &report);
  EXPECT_EQ(m.electrode_names, (std::vector<std::string>{"RA", "LA", "LL"}));
  EXPECT_EQ(report.excluded, (std::vector<std::string>{"A02"}));
  EXPECT_EQ(report.incomplete, (std::vector<std::string>{"A01"}));
  EXPECT_EQ(m.heart, heart_identity(g.heart));
  const std::vector<long> column = {2, 4, 1};  // RA, LA, LL in the recording
  for (long s = 0; s < 11; ++s) {
    double mean = 0.0;
    for (long c : column) mean += 1e-3 * raw(static_cast<double>(s), c) / 3.0;
    for (long k = 0; k < 3; ++k) {
      EXPECT_NEAR(m.ecg(s, k), 1e-3 * raw(static_cast<double>(s), column[static_cast<size_t>(k)]) - mean, 1e-12);
    }
  }
  // Every electrode the 12 leads need is kept: I = LA − RA whatever the reference.
  ASSERT_EQ(m.ecg12.rows(), 11);
  for (long s = 0; s < 11; ++s) {
    EXPECT_NEAR(m.ecg12(s, 0), 1e-3 * (raw(static_cast<double>(s), 4) - raw(static_cast<double>(s), 2)), 1e-12);
  }

  options.excluded = {"RA"};  // a limb electrode gone: no 12-lead ECG
  EXPECT_EQ(import_recording(r, g, uniform(11, 0.0, 1.0), options).ecg12.size(), 0);
  options.excluded = {"V7"};
  EXPECT_THROW(import_recording(r, g, uniform(11, 0.0, 1.0), options), InputError);
  r.names[0] = "marker";
  options.excluded = {};
  EXPECT_THROW(import_recording(r, g, uniform(11, 0.0, 1.0), options), InputError);
}

}  // namespace
}  // namespace cardiobo
