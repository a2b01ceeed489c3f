// `cardiobo bench simulate` and `bench integrator` through the command line: a small CPU case
// writes its result row; --step-kernel is checked before any work (a bad value, or a kernel asked
// of the CPU backend); the integrator's table has its rows and its schemes are checked.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::expect_clean_failure;
using test::run_cardiobo;

TEST(CliBench, SimulateWritesOneResultRowPerCase) {
  const std::string dir = std::filesystem::temp_directory_path() / ("cardiobo_bench_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const auto run = run_cardiobo("bench simulate --device cpu --no-reference --cases 600x2 --simulated-ms 2 --export " + dir);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  std::ifstream results(dir + "/cardiobo_results.tsv");
  std::string header, row, extra;
  ASSERT_TRUE(std::getline(results, header));
  ASSERT_TRUE(std::getline(results, row));
  EXPECT_FALSE(std::getline(results, extra)) << "one case, one row";
  EXPECT_EQ(row.rfind("600x2\t", 0), 0u) << row;
  std::istringstream fields(row);
  std::string name, nodes, count, nnz, steps, seconds, speed;
  fields >> name >> nodes >> count >> nnz >> steps >> seconds >> speed;
  EXPECT_EQ(count, "2");
  EXPECT_GT(std::stod(speed), 0.0);
  std::filesystem::remove_all(dir);
}

TEST(CliBench, StepKernelIsCheckedBeforeAnyWork) {
  expect_clean_failure("bench simulate --device cpu --cases 300x1 --step-kernel fastest", {"--step-kernel fastest", "per-step"});
  expect_clean_failure("bench simulate --device cpu --cases 300x1 --step-kernel resident",
                       {"--step-kernel resident", "--device cuda only"});
  const auto help = run_cardiobo("bench simulate --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.output.find("--step-kernel"), std::string::npos);
}

TEST(CliBench, IntegratorPrintsARowPerSchemeAndPrecisionAgainstItsReference) {
  const std::string heart = test::shared_prepared_heart().prepared;
  const auto run = run_cardiobo("bench integrator " + heart +
                                " --device cpu --schemes 1@0.5 4@0.5 --reference-factor 4 --set time.duration_ms=40");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  for (const char* row : {"\n1\t0.50\tfloat64\t", "\n1\t0.50\tfloat32\t", "\n4\t0.50\tfloat64\t", "\n4\t0.50\tfloat32\t"}) {
    EXPECT_NE(run.output.find(row), std::string::npos) << row << " in\n" << run.output;
  }
  expect_clean_failure("bench integrator " + heart + " --schemes 4x0.5", {"--schemes", "4x0.5", "SUBSTEPS@SAFETY"});
  expect_clean_failure("bench integrator " + heart + " --schemes 0@0.5", {"--schemes", "0@0.5"});
}

}  // namespace
}  // namespace cardiobo
