// Numerical corners through the command line: a decoder that saturates (every z decodes to one
// uniform θ, so the objective is flat), 0 % and 100 % infarcts, θ at the ends of [0, 1]. No output
// holds a NaN or an infinity except where the format says "not applicable" (the GP hyperparameters
// of the initial design's rows).

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <utility>
#include <string>
#include <vector>

#include "cardiobo/support/error.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

/// Every floating-point dataset and attribute of @p path that holds a value that is not finite.
std::vector<std::string> non_finite_entries(const std::string& path) {
  std::vector<std::string> found;
  const h5::File file = h5::File::open_read(path);
  std::vector<h5::Entry> entries = file.list("/");
  entries.insert(entries.begin(), h5::Entry{"/", true, {}, ""});
  for (const h5::Entry& entry : entries) {
    for (const std::string& name : file.attribute_names(entry.path)) {
      std::vector<double> values;
      try {
        values = file.attribute_doubles(entry.path, name);
      } catch (const FileError&) {
        continue;  // a text attribute
      }
      for (double v : values) {
        if (!std::isfinite(v)) found.push_back(entry.path + "@" + name);
      }
    }
    if (entry.is_group || (entry.type != "float32" && entry.type != "float64")) continue;
    if (entry.path == "/trace/hyperparameters") continue;
    for (double v : file.read<double>(entry.path)) {
      if (!std::isfinite(v)) {
        found.push_back(entry.path);
        break;
      }
    }
  }
  return found;
}

/// A copy of the CI VAE whose decoder's output layer has weights 0 and bias @p bias: every z
/// decodes to the same x = sigmoid(bias), a uniform θ.
std::string saturated_vae(const std::string& folder, double bias) {
  const std::string path = folder + "/saturated.h5";
  std::filesystem::copy_file(test::estimate_inputs().vae, path, std::filesystem::copy_options::overwrite_existing);
  h5::File file = h5::File::open_write(path);
  std::vector<float> parameters = file.read<float>("/parameters");
  const std::string layer = "/layers/decoder_output";
  const long weights = file.attribute_int(layer, "weight_offset"), biases = file.attribute_int(layer, "bias_offset");
  const long inputs = file.attribute_int(layer, "inputs"), outputs = file.attribute_int(layer, "outputs");
  for (long k = 0; k < inputs * outputs; ++k) parameters[static_cast<size_t>(weights + k)] = 0.0f;
  for (long k = 0; k < outputs; ++k) parameters[static_cast<size_t>(biases + k)] = static_cast<float>(bias);
  file.write("/parameters", parameters);
  file.close();
  return path;
}

class NumericalCorners : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(test::estimate_inputs().ok) << test::estimate_inputs().log; }
  std::string estimate(const std::string& vae, const std::string& measured, const std::string& out) const {
    return "estimate -q " + test::estimate_inputs().heart + " " + vae + " --ecg " + measured + test::kShort +
           " --budget 7 --seed 3 -o " + out;
  }
  std::string synth(const std::string& infarct, const std::string& out) const {
    return "synth -q " + test::estimate_inputs().heart + " --infarct \"" + infarct + "\"" + test::kShort + " -o " + out;
  }
};

TEST_F(NumericalCorners, ASaturatedDecoderGivesAFlatObjectiveAndFiniteResults) {
  const std::string dir = test::scratch_dir();
  for (const auto& [bias, infarct_fraction] : {std::pair<double, double>{40.0, 1.0}, {-40.0, 0.0}}) {
    const std::string vae = saturated_vae(dir, bias), out = dir + "/flat.h5";
    std::filesystem::remove(out);
    std::filesystem::remove(out + ".checkpoint.h5");
    const auto run = test::run_cardiobo(estimate(vae, test::estimate_inputs().measured, out));
    ASSERT_EQ(run.exit_code, 0) << run.output;
    const h5::File file = h5::File::open_read(out);
    const std::vector<double> values = file.read<double>("/trace/values");
    ASSERT_EQ(values.size(), 7u);
    for (double v : values) EXPECT_EQ(v, values.front()) << "bias " << bias;
    EXPECT_EQ(file.attribute_double("/metrics", "estimate_infarct_fraction"), infarct_fraction) << "bias " << bias;
    EXPECT_EQ(non_finite_entries(out), std::vector<std::string>{}) << "bias " << bias;
  }
}

TEST_F(NumericalCorners, NoAndWholeHeartInfarctsAndThetaAtItsEndsSimulateAndEstimateFinitely) {
  const std::string dir = test::scratch_dir();
  std::string every_segment = "1";
  for (int s = 2; s <= 18; ++s) every_segment += "," + std::to_string(s);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"none", "segments=7 theta=0.15"},  // θ healthy everywhere: a 0 % infarct
      {"whole", "segments=" + every_segment + " theta=0.5"},
      {"unexcitable", "segments=7,8 theta=1"},
      {"most_excitable", "segments=7,8 theta=0"}};
  for (const auto& [name, infarct] : cases) {
    const std::string measured = dir + "/" + name + ".h5";
    const auto made = test::run_cardiobo(synth(infarct, measured));
    ASSERT_EQ(made.exit_code, 0) << name << ": " << made.output;
    EXPECT_EQ(non_finite_entries(measured), std::vector<std::string>{}) << name;
  }
  for (const std::string name : {"none", "whole"}) {
    const std::string out = dir + "/estimate_" + name + ".h5";
    const auto run = test::run_cardiobo(estimate(test::estimate_inputs().vae, dir + "/" + name + ".h5", out));
    ASSERT_EQ(run.exit_code, 0) << name << ": " << run.output;
    EXPECT_EQ(non_finite_entries(out), std::vector<std::string>{}) << name;
    const h5::File file = h5::File::open_read(out);
    EXPECT_EQ(file.attribute_double("/metrics", "truth_infarct_fraction"), name == std::string("none") ? 0.0 : 1.0);
    const double dice = file.attribute_double("/metrics", "dice");
    EXPECT_GE(dice, 0.0);
    EXPECT_LE(dice, 1.0);
  }
}

}  // namespace
}  // namespace cardiobo
