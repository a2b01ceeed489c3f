// `mpirun -n 2` against serial runs: `cardiobo estimate` (rank 0 optimises, the batch's points are
// split over the ranks) and `cardiobo experiment` (the cases are split over the ranks). The CPU
// simulator's result for a field does not depend on the other fields of its run once a run holds
// two or more (its ECG is summed node by node in a fixed order; docs/study.md), and every share
// here holds at least two, so the traces are bit-identical. Run as a plain program that launches
// mpirun itself (label mpi).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "estimate_fixture.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

TEST(MpiEstimate, TwoRanksFollowTheSerialTrace) {
  const test::EstimateInputs& in = test::estimate_inputs();
  ASSERT_TRUE(in.ok) << in.log;
  const std::string dir = test::scratch_dir();
  const std::string arguments = " estimate -q " + in.heart + " " + in.vae + " --ecg " + in.measured + test::kShort +
                                " --budget 13 --batch 4 --seed 5 -o ";
  const auto serial = test::run_cardiobo(arguments + dir + "/serial.h5");
  ASSERT_EQ(serial.exit_code, 0) << serial.output;
  // Batches of 4 split 2 + 2, and the initial design of 5 splits 3 + 2: no share of one field.
  const std::string command = std::string(CARDIOBO_MPIRUN) + " " + CARDIOBO_EXECUTABLE + arguments + dir + "/mpi.h5 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_EQ(status, 0) << command;
  const BayesOptState a = test::read_trace(dir + "/serial.h5"), b = test::read_trace(dir + "/mpi.h5");
  ASSERT_EQ(b.evaluations(), 13);
  EXPECT_EQ(a.point_iteration, b.point_iteration);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_TRUE(same_trace(a, b));
  EXPECT_EQ(h5::File::open_read(dir + "/mpi.h5").attribute_int("/meta", "ranks"), 2);
}

TEST(MpiExperiment, TwoRanksGiveTheSerialResults) {
  ASSERT_TRUE(test::estimate_inputs().ok) << test::estimate_inputs().log;
  const std::string folder = test::study_folder(test::kQuickStudy);
  const auto serial = test::run_cardiobo("experiment -q " + folder + "/ci.yaml -o " + folder + "/serial");
  ASSERT_EQ(serial.exit_code, 0) << serial.output;
  const std::string command = std::string(CARDIOBO_MPIRUN) + " " + CARDIOBO_EXECUTABLE + " experiment -q " + folder +
                              "/ci.yaml -o " + folder + "/mpi 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  EXPECT_EQ(test::csv_without_seconds(folder + "/mpi/results.csv"), test::csv_without_seconds(folder + "/serial/results.csv"));
}

}  // namespace
}  // namespace cardiobo
