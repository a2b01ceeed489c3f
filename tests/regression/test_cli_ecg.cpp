// `cardiobo ecg import` and `ecg export` on the shared prepared heart: the formats a recording
// comes in, against the synthesised measurement they were made from.

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/measurement_file.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::expect_clean_failure;
using test::run_cardiobo;

constexpr const char* kShort = " --set time.duration_ms=40";

class CliEcg : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(test::shared_prepared_heart().ok) << test::shared_prepared_heart().log;
    heart = test::shared_prepared_heart().prepared;
    dir = test::scratch_dir();
    measured = dir + "/measured.h5";
    const auto run = run_cardiobo("synth -q " + heart + " --infarct \"segments=7,8\" --seed 2 -o " + measured + kShort);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    m = read_measurement(measured);
  }
  /// The measurement re-referenced to the average of its leads, as an import stores it.
  MatrixRM rereferenced() const {
    MatrixRM y = m.ecg;
    const Eigen::VectorXd mean = y.rowwise().mean();
    y.colwise() -= mean;
    return y;
  }
  std::string heart, dir, measured;
  Measurement m;
};

TEST_F(CliEcg, ExportedCsvImportsBackWithTheTwelveLeads) {
  // Reference: synth's measurement. The CSV holds 9 significant digits; the instants are the
  // model's own, so nothing is interpolated; the 12 leads are differences, blind to the reference.
  const std::string csv = dir + "/m.csv", back = dir + "/back.h5";
  ASSERT_EQ(run_cardiobo("ecg export -q " + measured + " -o " + csv).exit_code, 0);
  const auto run = run_cardiobo("ecg import -q " + heart + " " + csv + " -o " + back + kShort);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const Measurement b = read_measurement(back);
  ASSERT_EQ(b.electrode_names, m.electrode_names);
  EXPECT_EQ(b.times_ms, m.times_ms);
  EXPECT_EQ(b.heart, m.heart);
  const double peak = m.ecg.cwiseAbs().maxCoeff();
  EXPECT_LE((b.ecg - rereferenced()).cwiseAbs().maxCoeff(), 2e-9 * peak);
  ASSERT_EQ(b.ecg12.cols(), 12);
  EXPECT_LE((b.ecg12 - m.ecg12).cwiseAbs().maxCoeff(), 1e-8 * m.ecg12.cwiseAbs().maxCoeff());
  EXPECT_EQ(b.leads12_names, m.leads12_names);
}

TEST_F(CliEcg, HdfArraysTransposedAtTwiceTheRateAreAveragedOntoTheModel) {
  // A 2 kHz recording (the 1 kHz samples and their midpoints) stored leads × samples, as MATLAB
  // writes it. The triangle average over ±1 ms of those samples is, in closed form,
  // y(t) = 0.125 y(t−1) + 0.75 y(t) + 0.125 y(t+1) at interior instants and, at the first
  // (no sample before it), (1.25 y(0) + 0.25 y(1)) / 1.5.
  const long samples = m.ecg.rows(), leads = m.ecg.cols();
  const long fine = 2 * samples - 1;
  std::vector<double> values(static_cast<size_t>(leads * fine));
  for (long l = 0; l < leads; ++l) {
    for (long s = 0; s < fine; ++s) {
      const long a = s / 2, b = (s + 1) / 2;
      values[static_cast<size_t>(l * fine + s)] = 0.5 * (m.ecg(a, l) + m.ecg(b, l));
    }
  }
  const std::string arrays = dir + "/recording.h5", back = dir + "/arrays.h5";
  {
    h5::File file = h5::File::create(arrays);
    file.write("/potentials", values.data(), {static_cast<std::uint64_t>(leads), static_cast<std::uint64_t>(fine)});
    file.write_strings("/labels", m.electrode_names);
  }
  const auto run = run_cardiobo("ecg import -q " + heart + " " + arrays + " -o " + back +
                                " --dataset /potentials --names /labels --rate-hz 2000" + kShort);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const Measurement b = read_measurement(back);
  const MatrixRM y = rereferenced();
  for (long s = 0; s < samples - 1; ++s) {
    for (long l = 0; l < leads; ++l) {
      const double expected = s == 0 ? (1.25 * y(0, l) + 0.25 * y(1, l)) / 1.5
                                     : 0.125 * y(s - 1, l) + 0.75 * y(s, l) + 0.125 * y(s + 1, l);
      ASSERT_NEAR(b.ecg(s, l), expected, 1e-12) << s << " " << l;
    }
  }
}

TEST_F(CliEcg, TabSeparatedSecondsWithANamedTimeColumn) {
  // Reference: the CSV round trip. Same values, tab-separated, a lead column before the time
  // column, which is in seconds.
  const std::string tsv = dir + "/m.tsv", back = dir + "/tsv.h5";
  {
    std::ofstream out(tsv);
    out << m.electrode_names[0] << "\tseconds";
    for (size_t l = 1; l < m.electrode_names.size(); ++l) out << "\t" << m.electrode_names[l];
    out << "\n";
    char cell[40];
    for (long s = 0; s < m.ecg.rows(); ++s) {
      std::snprintf(cell, sizeof cell, "%.9g\t%.3f", m.ecg(s, 0), 1e-3 * m.times_ms[static_cast<size_t>(s)]);
      out << cell;
      for (long l = 1; l < m.ecg.cols(); ++l) {
        std::snprintf(cell, sizeof cell, "\t%.9g", m.ecg(s, l));
        out << cell;
      }
      out << "\n";
    }
  }
  const auto run = run_cardiobo("ecg import -q " + heart + " " + tsv + " -o " + back +
                                " --time-column seconds --time-units s" + kShort);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_LE((read_measurement(back).ecg - rereferenced()).cwiseAbs().maxCoeff(), 2e-9 * m.ecg.cwiseAbs().maxCoeff());
}

TEST_F(CliEcg, BadRecordingsFailWithOneLineAndNoOutput) {
  const std::string out = dir + "/bad.h5";
  const std::string csv = dir + "/m.csv";
  ASSERT_EQ(run_cardiobo("ecg export -q " + measured + " -o " + csv).exit_code, 0);
  auto table = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name;
    std::ofstream(path) << text;
    return path;
  };
  const std::string two = m.electrode_names[0] + "," + m.electrode_names[1];
  expect_clean_failure("ecg import " + heart + " " + csv + " -o " + out + " --set time.duration_ms=400",
                       {csv, "the recording covers 0–40 ms", "time.duration_ms"}, out);
  expect_clean_failure("ecg import " + heart + " " + csv + " -o " + out + " --start-ms 5" + kShort,
                       {csv, "the recording covers"}, out);
  const std::string marker = table("marker.csv", "t_ms,marker\n0,1\n1,2\n");
  expect_clean_failure("ecg import " + heart + " " + marker + " -o " + out + kShort,
                       {marker, "'marker' is not an electrode of this torso"}, out);
  const std::string word = table("word.csv", "t_ms," + two + "\n0,abc,1\n");
  expect_clean_failure("ecg import " + heart + " " + word + " -o " + out + kShort,
                       {word + ":2: column 2 (" + m.electrode_names[0] + "): 'abc' is not a number"}, out);
  const std::string ragged = table("ragged.csv", "t_ms," + two + "\n0,1\n");
  expect_clean_failure("ecg import " + heart + " " + ragged + " -o " + out + kShort, {ragged + ":2: 2 fields, the header has 3"}, out);
  expect_clean_failure("ecg import " + heart + " " + csv + " -o " + out + " --exclude Q1" + kShort,
                       {csv, "--exclude Q1", "no such lead"}, out);
  expect_clean_failure("ecg import " + heart + " " + dir + "/absent.csv -o " + out + kShort, {dir + "/absent.csv"}, out);
  expect_clean_failure("ecg import " + heart + " " + measured + ".xls -o " + out + kShort, {"unknown recording format '.xls'"}, out);
  expect_clean_failure("ecg import " + heart + " " + measured + " -o " + out + kShort, {measured, "no sampling instants", "--rate-hz"}, out);
  expect_clean_failure("ecg export " + heart + " -o " + dir + "/x.csv", {heart, "ecg export reads"}, dir + "/x.csv");
}

}  // namespace
}  // namespace cardiobo
