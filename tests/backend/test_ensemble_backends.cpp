// The ensemble simulator's contract, written once and run on every backend present through the
// public factory (cpu in float32 and float64; cuda in float32, skipped without a device): one
// field's result does not depend on the fields beside it, the front travels at the Nagumo speed,
// an uncoupled cell follows the single-cell integrator, and bad θ and a blown-up state are
// reported. The bitwise CPU/CUDA comparison on a real heart is tests/cuda/test_ensemble_parity.cpp.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "cardiobo/forward/aliev_panfilov.hpp"
#include "cardiobo/forward/backend.hpp"
#include "cardiobo/support/device.hpp"
#include "cardiobo/support/error.hpp"
#include "chain_problem.hpp"
#include "backend_target.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

using test::BackendTarget;
using test::chain_problem;
using test::target_name;

class EnsembleBackend : public test::BackendTest {
 protected:
  std::unique_ptr<EnsembleSimulator> simulator(const SimulationProblem& problem) const {
    return make_ensemble_simulator(device, problem, GetParam().precision);
  }
  /// Every field of one run of @p theta against its own run alone.
  void expect_fields_as_alone(const SimulationProblem& problem, const MatrixRM& theta) const {
    const long n = problem.nodes();
    const auto run = simulator(problem);
    const SimulationResult together = run->run(theta);
    // The CPU backend advances each field by the same arithmetic whatever B (a field alone included)
    // and sums its ECG over the nodes in one order, so everything is bitwise equal there: an estimate
    // split over MPI ranks depends on it. A GPU may pick another kernel variant for another B, whose
    // float32 sums run in another order: a crossing time then moves by a few ulps of the state's
    // slope, well inside 1e-4 relative, and the ECG product blocks differently.
    const bool exact = device.kind == DeviceKind::Cpu;
    const float ecg_tolerance = float64() ? 1e-11f : 1e-4f;
    auto same = [](float a, float c) { return (std::isnan(a) && std::isnan(c)) || a == c; };
    for (long b = 0; b < theta.cols(); ++b) {
      const SimulationResult alone = run->run(theta.col(b));
      for (long s = 0; s < together.samples(); ++s) {
        for (long l = 0; l < together.leads; ++l) {
          const float x = together.ecg[static_cast<size_t>((b * together.samples() + s) * together.leads + l)];
          const float y = alone.ecg[static_cast<size_t>(s * alone.leads + l)];
          if (exact) {
            ASSERT_EQ(x, y) << "B " << theta.cols() << " field " << b << " sample " << s << " lead " << l;
          } else {
            ASSERT_NEAR(x, y, ecg_tolerance * (1.0f + std::abs(y))) << "B " << theta.cols() << " field " << b;
          }
        }
      }
      for (long i = 0; i < n; ++i) {
        const size_t together_at = static_cast<size_t>(i * theta.cols() + b), alone_at = static_cast<size_t>(i);
        const float a = together.activation[together_at], c = alone.activation[alone_at];
        if (exact) {
          ASSERT_TRUE(same(a, c)) << "activation, node " << i << " field " << b << " of " << theta.cols();
          ASSERT_TRUE(same(together.repolarisation[together_at], alone.repolarisation[alone_at]))
              << "repolarisation, node " << i << " field " << b << " of " << theta.cols();
        } else {
          ASSERT_EQ(std::isnan(a), std::isnan(c)) << "node " << i << " field " << b;
          if (!std::isnan(a)) ASSERT_NEAR(a, c, 1e-4f * c) << "node " << i << " field " << b;
        }
      }
    }
  }
  bool float64() const { return GetParam().precision == Precision::Float64; }
};

TEST_P(EnsembleBackend, FieldsSimulatedTogetherEqualSingleRuns) {
  // 127 fields take every register block of the CPU sweep, in float32 (8 lanes: 64 + 32 + 16 + 8
  // + 7 left) and float64 (4 lanes: 3 × 32 + 16 + 8 + 4 + 3 left); printed seed: 99
  expect_fields_as_alone(chain_problem(80, 30.0, 1.0), test::random_uniform<MatrixRM>(80, 127, 0.1, 0.3, 99));
}

TEST_P(EnsembleBackend, NarrowBatchesEqualSingleRuns) {
  // B = 2…7, as an estimation's q makes them, take the CPU's row blocks for that many fields;
  // 83 nodes leave a short last block. printed seed: 98
  const SimulationProblem problem = chain_problem(83, 30.0, 1.0);
  for (long fields = 2; fields <= 7; ++fields) {
    expect_fields_as_alone(problem, test::random_uniform<MatrixRM>(83, fields, 0.1, 0.3, 98));
    if (HasFatalFailure()) return;
  }
}

TEST_P(EnsembleBackend, DeterministicAndWaveTravelsAtTheNagumoSpeed) {
  SimulationProblem problem = chain_problem(80, 30.0, 1.0);
  problem.duration = 15.0;
  const MatrixRM theta = MatrixRM::Constant(80, 1, 0.15);
  const auto run = simulator(problem);
  const SimulationResult a = run->run(theta), b = run->run(theta);
  EXPECT_EQ(a.ecg, b.ecg);
  // Every node activates, later the farther it is from the stimulated end; the front speed
  // approaches the Nagumo speed sqrt(kD/2)(1 − 2θ) (here D/h² = 30, resolved: h = 1 < front width).
  for (long i = 1; i < 80; ++i) ASSERT_GE(a.activation[static_cast<size_t>(i)], a.activation[static_cast<size_t>(i - 1)]);
  const double speed = 40.0 / (a.activation[60] - a.activation[20]);
  const double nagumo = std::sqrt(8.0 * 30.0 / 2.0) * (1.0 - 2.0 * 0.15);
  EXPECT_NEAR(speed / nagumo, 1.0, 0.15) << "speed " << speed << " vs Nagumo " << nagumo;
}

TEST_P(EnsembleBackend, IsolatedCellsFollowTheSingleCellIntegrator) {
  SimulationProblem problem = chain_problem(4, 0.0, 1.0);
  problem.duration = 30.0;
  const MatrixRM theta = MatrixRM::Constant(4, 1, 0.15);
  const SimulationResult result = simulator(problem)->run(theta);
  const CellTrace cell = simulate_cell(problem.model, 0.15, Pulse{0.0, 0.3, 2.0}, problem.dt, 30.0, Integrator::ForwardEuler);
  const ActionPotential ap = action_potential_features(cell);
  // The same forward-Euler steps in float64 agree to the float32 storage of the times (1e-6);
  // in float32 the state's rounding over 12 000 steps shifts the crossings by well under 1e-3.
  const double tolerance = float64() ? 1e-6 : 1e-3;
  EXPECT_NEAR(result.activation[0], ap.upstroke, tolerance * ap.upstroke);
  EXPECT_NEAR(result.repolarisation[0], ap.repolarised, tolerance * ap.repolarised);
  EXPECT_TRUE(std::isnan(result.activation[3]));  // not stimulated, not coupled
}

TEST_P(EnsembleBackend, BadThetaIsAnInputErrorAndABlowUpANumericalError) {
  SimulationProblem problem = chain_problem(20, 30.0, 1.0);
  const auto run = simulator(problem);
  EXPECT_THROW(run->run(MatrixRM::Constant(19, 1, 0.15)), InputError);
  MatrixRM theta = MatrixRM::Constant(20, 2, 0.15);
  theta(4, 1) = 1.5;
  EXPECT_THROW(run->run(theta), InputError);
  theta(4, 1) = NAN;
  EXPECT_THROW(run->run(theta), InputError);
  problem.dt = 0.05;  // 2/ρ = 2/(4·30) ≈ 0.017: unstable
  try {
    simulator(problem)->run(MatrixRM::Constant(20, 1, 0.15));
    FAIL() << "expected the blow-up to be reported";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
}

TEST_P(EnsembleBackend, AProblemThatDoesNotFitTheHeartIsRefusedBeforeAnyBackendTakesIt) {
  const SimulationProblem good = chain_problem(20, 30.0, 1.0);
  SimulationProblem short_stimulus = good;
  short_stimulus.stimulus.amplitude.pop_back();
  SimulationProblem substeps = good;
  substeps.reaction_substeps = 65;
  SimulationProblem transfer = good;
  transfer.transfer = MatrixRM::Zero(3, 19);
  for (const SimulationProblem* bad : {&short_stimulus, &substeps, &transfer}) {
    EXPECT_THROW(simulator(*bad), InputError);
  }
}

// The stimulus is switched at the steps of backend.hpp's rule on every backend: a cell whose
// stimulus window starts between two steps activates one step after the window's first step, as
// the rule puts it, not as its own rounding would.
TEST_P(EnsembleBackend, TheStimulusStartsAtTheFirstStepAtOrAfterItsOnset) {
  SimulationProblem problem = chain_problem(20, 30.0, 1.0);
  const double dt = problem.dt;
  for (size_t i = 0; i < problem.stimulus.onset.size(); ++i) {
    if (std::isfinite(problem.stimulus.onset[i])) {
      problem.stimulus.onset[i] = 10.3 * dt;
      problem.stimulus.end[i] += 10.3 * dt;
    }
  }
  const SimulationResult late = simulator(problem)->run(MatrixRM::Constant(20, 1, 0.15));
  for (size_t i = 0; i < problem.stimulus.onset.size(); ++i) {
    if (std::isfinite(problem.stimulus.onset[i])) problem.stimulus.onset[i] = 11.0 * dt;
  }
  const SimulationResult at_step = simulator(problem)->run(MatrixRM::Constant(20, 1, 0.15));
  // Onset 10.3 dt and 11 dt switch the current on at the same step, 11, so every node activates
  // at the same time to the bit.
  EXPECT_EQ(late.activation, at_step.activation);
}

TEST(StimulusSteps, TheFirstStepIsTheSmallestWhoseDoubleTimeReachesTheGivenTime) {
  const double dt = 0.0666666666666667;
  for (double time : {0.0, 1e-12, 0.5, 2.0 * dt, 2.0 * dt + 1e-15, 3.7, 123.456}) {
    long expected = 0;
    while (static_cast<double>(expected) * dt < time) ++expected;
    EXPECT_EQ(first_step_at_or_after(time, dt), expected) << "time " << time;
  }
  EXPECT_EQ(first_step_at_or_after(std::numeric_limits<double>::infinity(), dt), std::numeric_limits<int>::max());
  EXPECT_EQ(first_steps_at_or_after({0.5, 1.0}, 0.25), (std::vector<int>{2, 4}));
}

TEST_P(EnsembleBackend, ReactionSubStepsTrackAFineReferenceAtAStepNearTheStabilityLimit) {
  // The cable at 0.6 of its stability limit 2/ρ = 2/(4·30): forward Euler there has the reaction's
  // accuracy at a step 4× too long; four sub-steps give it back at the same one sparse product per
  // step. Reference: forward Euler, float64, at a tenth of today's step.
  SimulationProblem problem = chain_problem(80, 30.0, 1.0);
  problem.duration = 12.0;
  SimulationProblem reference = problem;
  reference.dt = problem.sample_interval / 310.0;  // ≈ 2.5e-4, a tenth of the chain's default step
  const SimulationResult fine =
      make_ensemble_simulator(cpu_device(), reference, Precision::Float64)->run(MatrixRM::Constant(80, 1, 0.15));
  problem.dt = problem.sample_interval / 8.0;  // ≈ 0.0097, 0.58 of 2/ρ
  const auto largest_error = [&](long substeps) {
    problem.reaction_substeps = substeps;
    const SimulationResult run = simulator(problem)->run(MatrixRM::Constant(80, 1, 0.15));
    double error = 0.0;
    for (long i = 0; i < 80; ++i) {
      EXPECT_FALSE(std::isnan(run.activation[static_cast<size_t>(i)])) << "node " << i << ", M " << substeps;
      error = std::max(error, std::abs(double(run.activation[static_cast<size_t>(i)]) - fine.activation[static_cast<size_t>(i)]));
    }
    return error;
  };
  const double euler = largest_error(1), multirate = largest_error(4);
  std::printf("largest activation error at dt = %.4g: forward Euler %.4g, 4 sub-steps %.4g (units; 1 ms = %.4g)\n",
              problem.dt, euler, multirate, 1.0 / 12.9);
  EXPECT_LT(multirate, 0.5 * euler);
  EXPECT_LT(multirate, 1.0 / 12.9);  // within 1 ms, issue 20's bound
}

INSTANTIATE_TEST_SUITE_P(Backends, EnsembleBackend,
                         ::testing::Values(BackendTarget{DeviceKind::Cpu, Precision::Float32},
                                           BackendTarget{DeviceKind::Cpu, Precision::Float64},
                                           BackendTarget{DeviceKind::Cuda, Precision::Float32}),
                         target_name);

}  // namespace
}  // namespace cardiobo
