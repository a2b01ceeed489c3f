// `mpirun` against serial runs: `cardiobo estimate` (every rank runs the estimator, the batch's fields are split
// over the ranks' simulators) and `cardiobo experiment` (the cases are split over the ranks). The CPU
// simulator's result for a field does not depend on the other fields of its run, however many
// (docs/estimate.md), so the traces are bit-identical for any number of ranks. And a rank that
// fails alone ends the whole job with its one message. Run as a plain program that launches
// mpirun itself (label mpi).

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

long occurrences(const std::string& text, const std::string& what) {
  long count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++count;
  return count;
}

std::string mpirun(int ranks) {
  return std::string(CARDIOBO_MPIEXEC_RANKS) + " " + std::to_string(ranks) + " --oversubscribe " + test::cardiobo_executable();
}

TEST(MpiEstimate, TwoAndThreeRanksFollowTheSerialTraceBitForBit) {
  const test::EstimateInputs& in = test::estimate_inputs();
  ASSERT_TRUE(in.ok) << in.log;
  const std::string dir = test::scratch_dir();
  const std::string arguments = " estimate -q " + in.heart + " " + in.vae + " --ecg " + in.measured + test::kShort +
                                " --budget 13 --batch 4 --seed 5 -o ";
  const auto serial = test::run_cardiobo(arguments + dir + "/serial.h5");
  ASSERT_EQ(serial.exit_code, 0) << serial.output;
  const BayesOptState a = test::read_trace(dir + "/serial.h5");
  // Two ranks split the batches of 4 as 2 + 2 and the initial design of 5 as 3 + 2; three ranks
  // as 2 + 1 + 1 and 2 + 2 + 1, so some shares are one field, simulated alone.
  for (int ranks : {2, 3}) {
    const std::string out = dir + "/mpi" + std::to_string(ranks) + ".h5";
    const std::string command = mpirun(ranks) + arguments + out + " 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    const BayesOptState b = test::read_trace(out);
    ASSERT_EQ(b.evaluations(), 13) << ranks << " ranks";
    EXPECT_EQ(a.point_iteration, b.point_iteration) << ranks << " ranks";
    EXPECT_EQ(a.iterations, b.iterations) << ranks << " ranks";
    EXPECT_TRUE(same_trace(a, b)) << ranks << " ranks";
    EXPECT_EQ(h5::File::open_read(out).attribute_int("/meta", "ranks"), ranks);
  }
}

TEST(MpiExperiment, TwoRanksGiveTheSerialResultsAndARankFailingAloneEndsTheJob) {
  ASSERT_TRUE(test::estimate_inputs().ok) << test::estimate_inputs().log;
  const std::string folder = test::study_folder(test::kQuickStudy);
  const auto serial = test::run_cardiobo("experiment -q " + folder + "/ci.yaml -o " + folder + "/serial");
  ASSERT_EQ(serial.exit_code, 0) << serial.output;
  const std::string command = std::string(CARDIOBO_MPIRUN) + " " + test::cardiobo_executable() + " experiment -q " + folder +
                              "/ci.yaml -o " + folder + "/mpi 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  EXPECT_EQ(test::csv_without_seconds(folder + "/mpi/results.csv"), test::csv_without_seconds(folder + "/serial/results.csv"));

  // A rank that fails alone while rank 0 works on its own cases (and would then wait for it at
  // the end) ends the job within seconds, with one line naming the rank and the cause: rank 1's
  // case finds a folder where its result belongs.
  const std::string blocked = folder + "/fault/runs/small-g1/fs.h5";
  std::filesystem::create_directories(blocked + "/in-the-way");
  const auto began = std::chrono::steady_clock::now();
  const auto fault = test::run_command(mpirun(2) + " experiment -q " + folder + "/ci.yaml -o " + folder + "/fault");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - began).count();
  EXPECT_NE(fault.exit_code, 0) << fault.output;
  EXPECT_LT(seconds, 30.0) << fault.output;
  EXPECT_EQ(occurrences(fault.output, "cardiobo: "), 1) << fault.output;
  EXPECT_NE(fault.output.find("cardiobo: error: rank 1: " + blocked + ": not a regular file"), std::string::npos)
      << fault.output;
  EXPECT_FALSE(std::filesystem::exists(folder + "/fault/results.csv"));
}

}  // namespace
}  // namespace cardiobo
