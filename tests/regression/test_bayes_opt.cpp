// Optimisation quality of the Bayesian-optimisation loop (include/cardiobo/bayes_opt.hpp) on the
// standard test functions (docs/bayes-opt.md): Branin–Hoo (minimum 0.397887) and Hartmann-6
// (minimum −3.32237), medians over 10 seeds, q = 1 and q = 4 (Kriging believer). The figures
// these tests print are recorded in docs/bayes-opt.md ("Measured quality").

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <vector>

#include "bayes_opt_functions.hpp"
#include "cardiobo/bayes_opt.hpp"

namespace cardiobo {
namespace {

constexpr int kSeeds = 10;

struct RunSummary {
  double best = 0.0;               ///< best g (the minimised function) after the budget
  long evaluations_to_target = 0;  ///< first evaluation (1-based) with g < target; budget + 1 if never
};

struct Study {
  std::vector<RunSummary> runs;
  double seconds = 0.0;
};

/// Runs 10 seeds within @p budget; with @p stop_at_target a run ends at its first value below
/// @p target (the test drives propose/observe itself), which is all the batch check needs.
Study study(const std::function<double(const Eigen::VectorXd&)>& g, const SearchBox& box, long initial_points,
            long budget, long batch_size, double target, bool stop_at_target) {
  Study out;
  const auto start = std::chrono::steady_clock::now();
  for (int seed = 0; seed < kSeeds; ++seed) {
    BayesOptOptions options;
    options.box = box;
    options.initial_points = initial_points;
    options.budget = budget;
    options.batch_size = batch_size;
    options.seed = static_cast<std::uint64_t>(seed);
    RunSummary summary{std::numeric_limits<double>::infinity(), budget + 1};
    BayesOptState state;
    while (state.evaluations() < budget && !(stop_at_target && summary.best < target)) {
      const BayesOptProposal proposal = propose(state, options);
      Eigen::VectorXd f(proposal.points.rows());
      for (long i = 0; i < f.size(); ++i) {
        const double value = g(proposal.points.row(i).transpose());
        f(i) = -value;  // BO maximises f = −g
        if (value < target && summary.evaluations_to_target > budget) summary.evaluations_to_target = state.evaluations() + i + 1;
        summary.best = std::min(summary.best, value);
      }
      observe(state, proposal, f);
    }
    out.runs.push_back(summary);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

/// The median of 10 values: the mean of the 5th and 6th smallest.
template <typename Get>
double median(const Study& s, Get get) {
  std::vector<double> v;
  for (const RunSummary& r : s.runs) v.push_back(static_cast<double>(get(r)));
  std::sort(v.begin(), v.end());
  return 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

void report(const char* name, long batch_size, long budget, const Study& s) {
  std::printf("[ %-8s ] q = %ld, budget %ld: median best %.6f, median evaluations to target %.1f, %.1f s for %d seeds; "
              "evaluations to target:",
              name, batch_size, budget, median(s, [](const RunSummary& r) { return r.best; }),
              median(s, [](const RunSummary& r) { return r.evaluations_to_target; }), s.seconds, kSeeds);
  for (const RunSummary& r : s.runs) std::printf(" %ld", r.evaluations_to_target);
  std::printf("\n");
}

/// Runs q = 1 within @p budget, then q = 4 (until each run reaches @p target, at most 1.5·budget),
/// and checks that q = 4 needs at most 1.5× the evaluations q = 1 needs (medians; docs/bayes-opt.md).
void check_quality(const char* name, const std::function<double(const Eigen::VectorXd&)>& g, const SearchBox& box,
                   long initial_points, long budget, double target) {
  const auto needs = [](const RunSummary& r) { return r.evaluations_to_target; };
  const auto best = [](const RunSummary& r) { return r.best; };
  const Study sequential = study(g, box, initial_points, budget, 1, target, false);
  report(name, 1, budget, sequential);
  EXPECT_LT(median(sequential, best), target);
  const double sequential_needs = median(sequential, needs);
  ASSERT_LE(sequential_needs, static_cast<double>(budget)) << "q = 1 does not reach the target within the budget";
  const Study batch = study(g, box, initial_points, budget * 3 / 2, 4, target, true);
  report(name, 4, budget * 3 / 2, batch);
  EXPECT_LE(median(batch, needs), 1.5 * sequential_needs);
}

TEST(BayesOptQuality, BraninReachesBelow0p41Within40Evaluations) {
  check_quality("branin", test::branin, {Eigen::Vector2d(-5.0, 0.0), Eigen::Vector2d(10.0, 15.0)}, 5, 40, 0.41);
}

TEST(BayesOptQuality, Hartmann6ReachesBelowMinus3Within120Evaluations) {
  check_quality("hartmann", test::hartmann6, SearchBox::cube(6, 0.0, 1.0), 10, 120, -3.0);
}

TEST(BayesOptFunctions, HaveTheirPublishedMinima) {
  // The published minimisers, given to 5–6 digits, reproduce the minima to that accuracy.
  const double pi = 3.14159265358979323846;
  for (const Eigen::Vector2d& x : {Eigen::Vector2d(-pi, 12.275), Eigen::Vector2d(pi, 2.275), Eigen::Vector2d(9.42478, 2.475)}) {
    EXPECT_NEAR(test::branin(x), test::kBraninMinimum, 1e-6);
  }
  Eigen::VectorXd x(6);
  x << 0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573;
  EXPECT_NEAR(test::hartmann6(x), test::kHartmann6Minimum, 1e-5);
}

}  // namespace
}  // namespace cardiobo
