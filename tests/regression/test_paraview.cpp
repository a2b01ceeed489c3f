// Every XDMF cardiobo writes, opened in real ParaView (pvbatch, Xdmf3 reader) as a user would:
// each grid must have cells, the array must be there, and a rendered PNG must show the heart
// (tools/render_xdmf.py). Skips, saying so, where ParaView is not installed
// (CARDIOBO_PARAVIEW=1 tools/setup.sh installs it).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::run_cardiobo;

bool on_path(const std::string& program) {
  return std::system(("command -v " + program + " > /dev/null 2>&1").c_str()) == 0;
}

/// pvbatch under a private X server from xvfb-run when it is installed (a DISPLAY inherited from
/// the environment may name a server that is not there), else on the display; empty when
/// ParaView cannot render here.
std::string paraview_command() {
  if (!on_path("pvbatch")) return "";
  if (on_path("xvfb-run")) return "xvfb-run -a pvbatch";
  return std::getenv("DISPLAY") != nullptr ? "pvbatch" : "";
}

class ParaView : public ::testing::Test {
 protected:
  void SetUp() override {
    pvbatch = paraview_command();
    if (pvbatch.empty()) GTEST_SKIP() << "ParaView (pvbatch, and xvfb-run or a display) not installed; "
                                         "CARDIOBO_PARAVIEW=1 tools/setup.sh installs it";
    dir = test::scratch_dir();
  }
  /// Renders @p xdmf coloured by @p array; the tool's output on failure.
  ::testing::AssertionResult renders(const std::string& xdmf, const std::string& array) const {
    const std::string png = dir + "/" + std::filesystem::path(xdmf).stem().string() + "_" + array + ".png";
    const std::string command = pvbatch + " " + test::source_path("tools/render_xdmf.py") + " " + xdmf +
                                " --array " + array + " -o " + png;
    // The X server xvfb-run starts is now and then not there when pvbatch connects (seen in CI,
    // about one run in three); that is the machine, not the file, so it is tried again.
    auto run = test::run_command(command);
    for (int retry = 0; retry < 3 && run.exit_code != 0 && run.output.find("bad X server connection") != std::string::npos; ++retry) {
      run = test::run_command(command);
    }
    if (run.exit_code != 0) return ::testing::AssertionFailure() << run.output;
    if (!std::filesystem::exists(png) || std::filesystem::file_size(png) < 1000) {
      return ::testing::AssertionFailure() << png << " missing or empty\n" << run.output;
    }
    return ::testing::AssertionSuccess() << run.output;
  }
  std::string pvbatch, dir;
};

TEST_F(ParaView, HeartSimulationAndEstimateFilesShowTheHeart) {
  const test::EstimateInputs& in = test::estimate_inputs();
  ASSERT_TRUE(in.ok) << in.log;
  const std::string heart = dir + "/heart.h5";
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 400 -o " + heart).exit_code, 0);
  EXPECT_TRUE(renders(dir + "/heart.xdmf", "segment"));

  const std::string sim = dir + "/sim.h5";
  const auto simulated = run_cardiobo("simulate -q " + in.heart + " --infarct \"segments=7,8\" --duration 60 --snapshots 20 -o " + sim);
  ASSERT_EQ(simulated.exit_code, 0) << simulated.output;
  EXPECT_TRUE(renders(dir + "/sim.xdmf", "activation_ms"));

  const std::string est = dir + "/est.h5";
  const auto estimated = run_cardiobo("estimate -q " + in.heart + " " + in.vae + " --ecg " + in.measured + " -o " + est +
                                      test::kShort + " --budget 6 --no-uncertainty");
  ASSERT_EQ(estimated.exit_code, 0) << estimated.output;
  EXPECT_TRUE(renders(dir + "/est.xdmf", "theta_estimate"));
}

}  // namespace
}  // namespace cardiobo
