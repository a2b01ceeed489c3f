#pragma once
// Standard global-optimisation test functions for the Bayesian-optimisation tests,
// as defined by Surjanovic & Bingham's Virtual Library of Simulation Experiments and Dixon &
// Szegő (1978), "The global optimisation problem: an introduction". Both are minimised; BO
// maximises f = −g.

#include <Eigen/Core>
#include <cmath>
#include <functional>

#include "cardiobo/inference/bayes_opt.hpp"

namespace cardiobo::test {

/// Branin–Hoo on [−5, 10] × [0, 15]; global minimum 0.397887 at (−π, 12.275), (π, 2.275) and (9.42478, 2.475).
inline double branin(const Eigen::VectorXd& x) {
  constexpr double kPi = 3.14159265358979323846;
  const double b = 5.1 / (4.0 * kPi * kPi);
  const double c = 5.0 / kPi;
  const double t = 1.0 / (8.0 * kPi);
  const double a = x(1) - b * x(0) * x(0) + c * x(0) - 6.0;
  return a * a + 10.0 * (1.0 - t) * std::cos(x(0)) + 10.0;
}
constexpr double kBraninMinimum = 0.397887;

/// Hartmann-6 on [0, 1]^6; global minimum −3.32237 at (0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573).
inline double hartmann6(const Eigen::VectorXd& x) {
  static const double alpha[4] = {1.0, 1.2, 3.0, 3.2};
  static const double a[4][6] = {{10, 3, 17, 3.5, 1.7, 8},
                                 {0.05, 10, 17, 0.1, 8, 14},
                                 {3, 3.5, 1.7, 10, 17, 8},
                                 {17, 8, 0.05, 10, 0.1, 14}};
  static const double p[4][6] = {{0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886},
                                 {0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991},
                                 {0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650},
                                 {0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381}};
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    double inner = 0.0;
    for (int j = 0; j < 6; ++j) inner += a[i][j] * (x(j) - p[i][j]) * (x(j) - p[i][j]);
    sum += alpha[i] * std::exp(-inner);
  }
  return -sum;
}
constexpr double kHartmann6Minimum = -3.32237;

/// The BO loop of bayes_opt.hpp on a plain function of a batch of points: propose → @p objective →
/// observe until the budget is spent, from @p start, @p after_each called after every observe. The
/// product runs the same propose/observe through its estimation drivers; the tests of the BO
/// itself need no simulator.
inline BayesOptState bayes_opt_loop(const std::function<Eigen::VectorXd(const MatrixRM&)>& objective,
                                    const BayesOptOptions& options, BayesOptState start = {},
                                    const std::function<void(const BayesOptState&)>& after_each = {}) {
  check_bayes_opt_options(options, "bayes-opt");
  BayesOptState state = std::move(start);
  while (state.evaluations() < options.budget) {
    const BayesOptProposal proposal = propose(state, options);
    observe(state, proposal, objective(proposal.points));
    if (after_each) after_each(state);
  }
  return state;
}

}  // namespace cardiobo::test
