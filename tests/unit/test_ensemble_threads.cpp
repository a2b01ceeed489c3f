// The CPU ensemble simulator on several OpenMP threads (ensemble_cpu.cpp, ThreadingChoice).

#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/device.hpp"
#include "chain_problem.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::chain_problem;

TEST(CpuEnsembleThreads, ResultsDoNotDependOnHowManyThreadsRanTheSteps) {
  // Small runs time one thread against all and switch between them mid-run (ThreadingChoice);
  // every node's arithmetic is the same either way, so one thread and two give the same bits,
  // run after run (the choice carries over).
  const SimulationProblem problem = chain_problem(80, 30.0, 1.0);
  const MatrixRM theta = test::random_uniform<MatrixRM>(80, 2, 0.1, 0.3, 7);  // printed seed: 7
  const int before = omp_get_max_threads();
  omp_set_num_threads(1);
  const SimulationResult one = make_ensemble_simulator(cpu_device(), problem)->run(theta);
  omp_set_num_threads(2);
  const auto simulator = make_ensemble_simulator(cpu_device(), problem);
  for (int repeat = 0; repeat < 3; ++repeat) {
    const SimulationResult two = simulator->run(theta);
    EXPECT_EQ(two.ecg, one.ecg) << "run " << repeat;
    for (size_t k = 0; k < one.activation.size(); ++k) {
      ASSERT_TRUE((std::isnan(one.activation[k]) && std::isnan(two.activation[k])) || one.activation[k] == two.activation[k])
          << "node-field " << k << ", run " << repeat;
    }
  }
  omp_set_num_threads(before);
}

}  // namespace
}  // namespace cardiobo
