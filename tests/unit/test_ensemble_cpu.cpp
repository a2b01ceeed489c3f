// The CPU ensemble simulator on operators built here (a ring-graph Laplacian and isolated cells),
// against single-field runs and the single-cell integrator.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cardiobo/backend.hpp"
#include "cardiobo/error.hpp"
#include "chain_problem.hpp"

namespace cardiobo {
namespace {

using test::chain_problem;

MatrixRM random_theta(long n, long fields, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.1, 0.3);
  MatrixRM theta(n, fields);
  for (long k = 0; k < theta.size(); ++k) theta.data()[k] = uniform(rng);
  return theta;
}

TEST(EnsembleCpu, FieldsSimulatedTogetherEqualSingleRuns) {
  const SimulationProblem problem = chain_problem(80, 30.0, 1.0);
  const MatrixRM theta = random_theta(80, 7, 99);  // printed seed: 99
  for (Precision precision : {Precision::Float32, Precision::Float64}) {
    auto simulator = cpu::make_ensemble_simulator(problem, precision);
    const SimulationResult together = simulator->run(theta);
    for (long b = 0; b < theta.cols(); ++b) {
      const SimulationResult alone = simulator->run(theta.col(b));
      // The state is advanced by the same arithmetic whatever B (activation below is bitwise equal);
      // the ECG product H·u may block differently for a different B, so it agrees to rounding.
      const float tolerance = precision == Precision::Float32 ? 1e-5f : 1e-12f;
      for (long s = 0; s < together.samples(); ++s) {
        for (long l = 0; l < together.leads; ++l) {
          const float x = together.ecg[static_cast<size_t>((b * together.samples() + s) * together.leads + l)];
          const float y = alone.ecg[static_cast<size_t>(s * alone.leads + l)];
          ASSERT_NEAR(x, y, tolerance * (1.0f + std::abs(y))) << "field " << b << " sample " << s;
        }
      }
      for (long i = 0; i < 80; ++i) {
        const float a = together.activation[static_cast<size_t>(i * theta.cols() + b)], c = alone.activation[static_cast<size_t>(i)];
        ASSERT_TRUE((std::isnan(a) && std::isnan(c)) || a == c) << "node " << i << " field " << b;
      }
    }
  }
}

TEST(EnsembleCpu, DeterministicAndWaveTravelsAlongTheChain) {
  SimulationProblem problem = chain_problem(80, 30.0, 1.0);
  problem.duration = 15.0;
  const MatrixRM theta = MatrixRM::Constant(80, 1, 0.15);
  auto simulator = cpu::make_ensemble_simulator(problem, Precision::Float64);
  const SimulationResult a = simulator->run(theta), b = simulator->run(theta);
  EXPECT_EQ(a.ecg, b.ecg);
  // Every node activates, later the farther it is from the stimulated end; the front speed
  // approaches the Nagumo speed sqrt(kD/2)(1 − 2θ) (here D/h² = 30, resolved: h = 1 < front width).
  for (long i = 1; i < 80; ++i) ASSERT_GE(a.activation[static_cast<size_t>(i)], a.activation[static_cast<size_t>(i - 1)]);
  const double speed = 40.0 / (a.activation[60] - a.activation[20]);
  const double nagumo = std::sqrt(8.0 * 30.0 / 2.0) * (1.0 - 2.0 * 0.15);
  EXPECT_NEAR(speed / nagumo, 1.0, 0.15) << "speed " << speed << " vs Nagumo " << nagumo;
}

TEST(EnsembleCpu, IsolatedCellsFollowTheSingleCellIntegrator) {
  SimulationProblem problem = chain_problem(4, 0.0, 1.0);
  problem.duration = 30.0;
  const MatrixRM theta = MatrixRM::Constant(4, 1, 0.15);
  const SimulationResult result = cpu::make_ensemble_simulator(problem, Precision::Float64)->run(theta);
  const CellTrace cell = simulate_cell(problem.model, 0.15, Pulse{0.0, 0.3, 2.0}, problem.dt, 30.0, Integrator::ForwardEuler);
  const ActionPotential ap = action_potential_features(cell);
  // Activation times are stored as float32.
  EXPECT_NEAR(result.activation[0], ap.upstroke, 1e-6 * ap.upstroke);
  EXPECT_NEAR(result.repolarisation[0], ap.repolarised, 1e-6 * ap.repolarised);
  EXPECT_TRUE(std::isnan(result.activation[3]));  // not stimulated, not coupled
}

TEST(EnsembleCpu, BadThetaAndBlowUpAreReported) {
  SimulationProblem problem = chain_problem(20, 30.0, 1.0);
  auto simulator = cpu::make_ensemble_simulator(problem, Precision::Float32);
  EXPECT_THROW(simulator->run(MatrixRM::Constant(19, 1, 0.15)), InputError);
  MatrixRM theta = MatrixRM::Constant(20, 2, 0.15);
  theta(4, 1) = 1.5;
  EXPECT_THROW(simulator->run(theta), InputError);
  theta(4, 1) = NAN;
  EXPECT_THROW(simulator->run(theta), InputError);
  problem.dt = 0.05;  // 2/ρ = 2/(4·30) ≈ 0.017: unstable
  try {
    cpu::make_ensemble_simulator(problem, Precision::Float64)->run(MatrixRM::Constant(20, 1, 0.15));
    FAIL() << "expected the blow-up to be reported";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite at step"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cardiobo
