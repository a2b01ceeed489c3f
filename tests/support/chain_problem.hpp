#pragma once
// A one-dimensional cable as a SimulationProblem, for the ensemble simulators' tests.

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "cardiobo/forward/backend.hpp"

namespace cardiobo::test {

/// A = D·L after @p quiet uncoupled nodes, with L the Laplacian of a chain of @p n nodes of
/// spacing @p h (du/dt = D ∂²u/∂x² in 1-D); the chain's first three nodes stimulated (0.3 units at
/// amplitude 2), the quiet ones never, so they stay at rest; @p leads random ECG leads (seed 4242).
inline SimulationProblem chain_problem(long n, double diffusion, double h, long quiet = 0, long leads = 3) {
  SimulationProblem problem;
  const long total = quiet + n;
  std::vector<Eigen::Triplet<double, std::int32_t>> triplets;
  for (long i = 0; i < quiet; ++i) triplets.emplace_back(i, i, 0.0);
  const double c = diffusion / (h * h);
  for (long i = quiet; i < total; ++i) {
    double diagonal = 0.0;
    if (i > quiet) triplets.emplace_back(i, i - 1, c), diagonal -= c;
    if (i + 1 < total) triplets.emplace_back(i, i + 1, c), diagonal -= c;
    triplets.emplace_back(i, i, diagonal);
  }
  problem.diffusion.resize(total, total);
  problem.diffusion.setFromTriplets(triplets.begin(), triplets.end());
  std::mt19937_64 rng(4242);
  std::normal_distribution<double> normal(0.0, 1.0);
  problem.transfer.resize(leads, total);
  for (long k = 0; k < problem.transfer.size(); ++k) problem.transfer.data()[k] = normal(rng);
  problem.stimulus.onset.assign(static_cast<size_t>(total), INFINITY);
  problem.stimulus.end.assign(static_cast<size_t>(total), INFINITY);
  problem.stimulus.amplitude.assign(static_cast<size_t>(total), 0.0);
  for (long i = quiet; i < quiet + 3 && i < total; ++i) {
    problem.stimulus.onset[static_cast<size_t>(i)] = 0.0;
    problem.stimulus.end[static_cast<size_t>(i)] = 0.3;
    problem.stimulus.amplitude[static_cast<size_t>(i)] = 2.0;
  }
  problem.dt = 0.0025;
  problem.duration = 6.0;
  problem.sample_interval = 0.0775;
  return problem;
}

}  // namespace cardiobo::test
