// Single-cell Aliev–Panfilov (docs/simulation.md). Reference: classical RK4 at a 100× smaller step.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "cardiobo/forward/aliev_panfilov.hpp"
#include "cardiobo/forward/forward_config.hpp"

namespace cardiobo {
namespace {

/// The production step: the reaction accuracy limit time.max_dt_ms of the default config.
double production_dt(const AlievPanfilovParameters& p) { return TimeConfig{}.max_dt_ms / p.ms_per_unit; }

TEST(AlievPanfilov, ActionPotentialMatchesRk4AtAHundredfoldSmallerStep) {
  const AlievPanfilovParameters p;
  const Pulse pulse{0.0, 2.0 / p.ms_per_unit, 2.0};
  const double dt = production_dt(p);
  // The reference step divides the pulse duration's steps exactly, so both runs apply the same charge.
  const ActionPotential reference =
      action_potential_features(simulate_cell(p, 0.15, pulse, dt / 100.0, 40.0, Integrator::RungeKutta4));
  const ActionPotential euler = action_potential_features(simulate_cell(p, 0.15, pulse, dt, 40.0, Integrator::ForwardEuler));
  std::printf("APD %.1f ms (reference %.1f), peak %.4f (%.4f), (du/dt)max %.4f (%.4f) per unit\n",
              euler.duration() * p.ms_per_unit, reference.duration() * p.ms_per_unit, euler.peak, reference.peak,
              euler.upstroke_velocity, reference.upstroke_velocity);
  EXPECT_NEAR(euler.upstroke_velocity / reference.upstroke_velocity, 1.0, 0.01);
  EXPECT_NEAR(euler.peak / reference.peak, 1.0, 0.01);
  EXPECT_NEAR(euler.duration() / reference.duration(), 1.0, 0.01);
  // The activation instant agrees to well within the 1 ms ECG sampling interval.
  EXPECT_NEAR(euler.upstroke * p.ms_per_unit, reference.upstroke * p.ms_per_unit, 0.1);
  // docs/simulation.md: with the 1996 parameters a cell's action potential lasts about 300 ms.
  EXPECT_GT(reference.duration() * p.ms_per_unit, 250.0);
  EXPECT_LT(reference.duration() * p.ms_per_unit, 400.0);
}

TEST(AlievPanfilov, InfarctedCellDoesNotFire) {
  const AlievPanfilovParameters p;
  const Pulse weak{0.0, 2.0 / p.ms_per_unit, 1.0};  // lifts u to ≈ 0.16: above θ = 0.15, below θ = 0.5
  const ActionPotential healthy = action_potential_features(simulate_cell(p, 0.15, weak, 0.001, 30.0, Integrator::RungeKutta4));
  const ActionPotential infarct = action_potential_features(simulate_cell(p, 0.5, weak, 0.001, 30.0, Integrator::RungeKutta4));
  EXPECT_TRUE(std::isfinite(healthy.upstroke));
  EXPECT_FALSE(std::isfinite(infarct.upstroke));
  EXPECT_LT(infarct.peak, 0.5);
}

TEST(AlievPanfilov, ConstantEpsilonPlateauLastsInProportionTo1OverEpsilon) {
  // With ε constant the plateau is a slow drift of v along the u-nullcline at rate ε, so its
  // duration scales as 1/ε (slow–fast analysis). With ε = 0.01 it lasts ≈ 125 units, five times
  // the 1996 model's 25: the variant needs its own time scale (docs/simulation.md).
  AlievPanfilovParameters p;
  p.constant_epsilon = true;
  const Pulse pulse{0.0, 0.2, 2.0};
  std::vector<double> scaled;
  for (double epsilon : {0.01, 0.02}) {
    p.epsilon_constant = epsilon;
    const ActionPotential ap = action_potential_features(simulate_cell(p, 0.15, pulse, 0.001, 300.0, Integrator::RungeKutta4));
    std::printf("constant epsilon %.3f: APD %.2f model units\n", epsilon, ap.duration());
    ASSERT_TRUE(std::isfinite(ap.duration()));
    scaled.push_back(ap.duration() * epsilon);
  }
  EXPECT_NEAR(scaled[0] / scaled[1], 1.0, 0.05);
  const AlievPanfilovParameters variable;
  const ActionPotential reference = action_potential_features(simulate_cell(variable, 0.15, pulse, 0.001, 60.0, Integrator::RungeKutta4));
  EXPECT_GT(scaled[0] / 0.01, 3.0 * reference.duration());
}

TEST(AlievPanfilov, RatesMatchTheClosedForm) {
  const AlievPanfilovParameters p;
  const double u = 0.37, v = 0.21, theta = 0.15, current = 0.3;
  double du = 0.0, dv = 0.0;
  aliev_panfilov_rates(u, v, theta, current, p, du, dv);
  EXPECT_DOUBLE_EQ(du, -8.0 * u * (u - theta) * (u - 1.0) - u * v + current);
  EXPECT_DOUBLE_EQ(dv, (0.002 + 0.2 * v / (u + 0.3)) * (-v - 8.0 * u * (u - theta - 1.0)));
}

}  // namespace
}  // namespace cardiobo

namespace cardiobo {
namespace {

TEST(AlievPanfilovNodeStep, SubStepsAreForwardEulerAtTheSubStepUnderAHeldDiffusionTerm) {
  // One node step of dt with M sub-steps under a held diffusion term D equals M forward-Euler
  // steps of dt/M of du/dt = D + reaction, bit for bit; with M = 1 it is the whole step's Euler.
  const AlievPanfilovParameters parameters;
  for (const long substeps : {1L, 4L}) {
    const auto constants = reaction_constants<double>(parameters, substeps);
    const auto single = reaction_constants<double>(parameters, 1);
    const double dt = 0.008, h = dt / static_cast<double>(substeps), held = 0.37;
    double u = 0.2, v = 0.05, u_euler = u, v_euler = v;
    for (int step = 0; step < 50; ++step) {
      u = aliev_panfilov_math::node_step(u, v, 0.15, 0.0, held, constants, dt);
      for (long s = 0; s < substeps; ++s) u_euler = aliev_panfilov_math::node_step(u_euler, v_euler, 0.15, 0.0, held, single, h);
      ASSERT_EQ(u, u_euler) << "M " << substeps << " step " << step;
      ASSERT_EQ(v, v_euler) << "M " << substeps << " step " << step;
    }
  }
}

}  // namespace
}  // namespace cardiobo
